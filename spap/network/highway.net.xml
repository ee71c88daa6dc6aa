<?xml version="1.0" encoding="UTF-8"?>

<!-- generated on 2026-12-18T07:19:35.868073+00:00 by Eclipse SUMO netconvert 1.28.0
<netconvertConfiguration xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/netconvertConfiguration.xsd">

    <input>
        <node-files value="highway.nod.xml"/>
        <edge-files value="highway.edg.xml"/>
        <connection-files value="highway.con.xml"/>
    </input>

    <output>
        <output-file value="highway.net.xml"/>
    </output>

    <junctions>
        <no-internal-links value="true"/>
        <no-turnarounds value="true"/>
    </junctions>

    <report>
        <no-warnings value="true"/>
    </report>

</netconvertConfiguration>
-->

<net version="1.20" junctionCornerDetail="5" limitTurnSpeed="5.50" xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/net_file.xsd">

    <location netOffset="0.00,40.00" convBoundary="0.00,0.00,1350.00,40.00" origBoundary="0.00,-40.00,1350.00,0.00" projParameter="!"/>

    <edge id="approach" from="start" to="diverge" priority="-1" length="350.00">
        <lane id="approach_0" index="0" speed="30.00" length="350.00" shape="0.00,32.00 393.79,32.00"/>
        <lane id="approach_1" index="1" speed="30.00" length="350.00" shape="0.00,35.20 393.79,35.20"/>
        <lane id="approach_2" index="2" speed="30.00" length="350.00" shape="0.00,38.40 393.79,38.40"/>
    </edge>
    <edge id="main" from="diverge" to="end" priority="-1" length="1000.00">
        <lane id="main_0" index="0" speed="30.00" length="1000.00" shape="426.00,32.00 1350.00,32.00"/>
        <lane id="main_1" index="1" speed="30.00" length="1000.00" shape="426.00,35.20 1350.00,35.20"/>
        <lane id="main_2" index="2" speed="30.00" length="1000.00" shape="426.00,38.40 1350.00,38.40"/>
    </edge>
    <edge id="ramp" from="diverge" to="ramp_end" priority="-1" length="300.00">
        <lane id="ramp_0" index="0" speed="30.00" length="300.00" shape="425.75,28.29 649.79,-1.59"/>
    </edge>

    <junction id="diverge" type="priority" x="350.00" y="40.00" incLanes="approach_0 approach_1 approach_2" intLanes="" shape="426.00,40.00 426.00,30.40 425.96,29.87 425.54,26.70 418.80,27.71 413.82,28.60 409.72,29.34 405.60,29.91 400.59,30.27 393.79,30.40 393.79,40.00">
        <request index="0" response="0000" foes="0000"/>
        <request index="1" response="0000" foes="0000"/>
        <request index="2" response="0000" foes="0000"/>
        <request index="3" response="0000" foes="0000"/>
    </junction>
    <junction id="end" type="dead_end" x="1350.00" y="40.00" incLanes="main_0 main_1 main_2" intLanes="" shape="1350.00,30.40 1350.00,40.00"/>
    <junction id="ramp_end" type="dead_end" x="650.00" y="0.00" incLanes="ramp_0" intLanes="" shape="649.58,-3.17 650.00,0.00"/>
    <junction id="start" type="dead_end" x="0.00" y="40.00" incLanes="" intLanes="" shape="0.00,40.00 0.00,30.40"/>

    <connection from="approach" to="ramp" fromLane="0" toLane="0" dir="R" state="M"/>
    <connection from="approach" to="main" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from="approach" to="main" fromLane="1" toLane="1" dir="s" state="M"/>
    <connection from="approach" to="main" fromLane="2" toLane="2" dir="s" state="M"/>

</net>
