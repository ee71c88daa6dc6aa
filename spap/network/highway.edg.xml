<?xml version="1.0" encoding="UTF-8"?>
<edges>
    <edge id="approach" from="start" to="diverge" numLanes="3" speed="30.0" length="350.0"/>
    <edge id="main" from="diverge" to="end" numLanes="3" speed="30.0" length="1000.0"/>
    <edge id="ramp" from="diverge" to="ramp_end" numLanes="1" speed="30.0" length="300.0"/>
</edges>
