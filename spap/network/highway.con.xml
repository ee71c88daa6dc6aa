<?xml version="1.0" encoding="UTF-8"?>
<connections>
    <connection from="approach" to="main" fromLane="0" toLane="0"/>
    <connection from="approach" to="main" fromLane="1" toLane="1"/>
    <connection from="approach" to="main" fromLane="2" toLane="2"/>
    <connection from="approach" to="ramp" fromLane="0" toLane="0"/>
</connections>
