<?xml version="1.0" encoding="UTF-8"?>
<!-- Three-lane highway with an off-ramp diverging from the rightmost lane. -->
<nodes>
    <node id="start" x="0.0" y="0.0" type="priority"/>
    <node id="diverge" x="350.0" y="0.0" type="priority"/>
    <node id="end" x="1350.0" y="0.0" type="priority"/>
    <node id="ramp_end" x="650.0" y="-40.0" type="priority"/>
</nodes>
