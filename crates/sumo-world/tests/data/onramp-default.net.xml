<?xml version="1.0" encoding="UTF-8"?>

<!-- generated on 2026-12-24T07:22:16.597857+00:00 by Eclipse SUMO netconvert 1.28.0
<netconvertConfiguration xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/netconvertConfiguration.xsd">

    <input>
        <node-files value="/tmp/sumo-world-tests-18524/building-18524-ThreadId(2)-e348f4a32b3f52cb/onramp.nod.xml"/>
        <edge-files value="/tmp/sumo-world-tests-18524/building-18524-ThreadId(2)-e348f4a32b3f52cb/onramp.edg.xml"/>
        <connection-files value="/tmp/sumo-world-tests-18524/building-18524-ThreadId(2)-e348f4a32b3f52cb/onramp.con.xml"/>
    </input>

    <output>
        <output-file value="/tmp/sumo-world-tests-18524/building-18524-ThreadId(2)-e348f4a32b3f52cb/onramp.net.xml"/>
    </output>

    <processing>
        <offset.disable-normalization value="true"/>
    </processing>

    <junctions>
        <no-turnarounds value="true"/>
    </junctions>

</netconvertConfiguration>
-->

<net version="1.20" junctionCornerDetail="5" limitTurnSpeed="5.50" xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/net_file.xsd">

    <location netOffset="0.00,0.00" convBoundary="-300.00,-24.07,650.00,1.60" origBoundary="-300.00,-24.07,650.00,1.60" projParameter="!"/>

    <edge id=":acc_end_0" function="internal">
        <lane id=":acc_end_0_0" index="0" speed="30.00" length="8.00" width="3.20" shape="196.00,0.00 204.00,0.00"/>
    </edge>
    <edge id=":join_0" function="internal">
        <lane id=":join_0_0" index="0" speed="30.00" length="3.00" width="3.20" shape="-1.50,-3.20 1.50,-3.20"/>
    </edge>
    <edge id=":join_1" function="internal">
        <lane id=":join_1_0" index="0" speed="30.00" length="3.00" width="3.20" shape="-1.50,-0.00 1.50,0.00"/>
    </edge>

    <edge id="main_acc" from="join" to="acc_end" priority="2">
        <lane id="main_acc_0" index="0" speed="30.00" length="194.50" width="3.20" acceleration="1" shape="1.50,-3.20 196.00,-3.20"/>
        <lane id="main_acc_1" index="1" speed="30.00" length="194.50" width="3.20" shape="1.50,0.00 196.00,0.00"/>
    </edge>
    <edge id="main_down" from="acc_end" to="down" priority="2">
        <lane id="main_down_0" index="0" speed="30.00" length="446.00" width="3.20" shape="204.00,0.00 650.00,0.00"/>
    </edge>
    <edge id="main_up" from="up" to="join" priority="2">
        <lane id="main_up_0" index="0" speed="30.00" length="298.50" width="3.20" shape="-300.00,-0.00 -1.50,-0.00"/>
    </edge>
    <edge id="ramp" from="ramp_start" to="join" priority="1" spreadType="center" shape="-198.54,-24.07 -193.65,-23.04 -188.75,-22.04 -183.84,-21.06 -178.94,-20.11 -174.02,-19.19 -169.10,-18.29 -164.18,-17.42 -159.25,-16.57 -154.32,-15.75 -149.38,-14.96 -144.44,-14.19 -139.50,-13.44 -134.55,-12.73 -129.60,-12.04 -124.64,-11.37 -119.68,-10.73 -114.72,-10.12 -109.76,-9.53 -104.79,-8.97 -99.82,-8.43 -94.84,-7.92 -89.87,-7.44 -84.89,-6.98 -79.91,-6.55 -74.92,-6.14 -69.94,-5.76 -64.95,-5.41 -59.96,-5.08 -54.97,-4.78 -49.98,-4.51 -44.98,-4.26 -39.99,-4.04 -34.99,-3.84 -29.99,-3.67 -25.00,-3.53 -20.00,-3.41 -15.00,-3.32 -10.00,-3.25 -5.00,-3.21 0.00,-3.20">
        <lane id="ramp_0" index="0" speed="30.00" length="198.50" width="3.20" shape="-198.54,-24.07 -193.65,-23.04 -188.75,-22.04 -183.84,-21.06 -178.94,-20.11 -174.02,-19.19 -169.10,-18.29 -164.18,-17.42 -159.25,-16.57 -154.32,-15.75 -149.38,-14.96 -144.44,-14.19 -139.50,-13.44 -134.55,-12.73 -129.60,-12.04 -124.64,-11.37 -119.68,-10.73 -114.72,-10.12 -109.76,-9.53 -104.79,-8.97 -99.82,-8.43 -94.84,-7.92 -89.87,-7.44 -84.89,-6.98 -79.91,-6.55 -74.92,-6.14 -69.94,-5.76 -64.95,-5.41 -59.96,-5.08 -54.97,-4.78 -49.98,-4.51 -44.98,-4.26 -39.99,-4.04 -34.99,-3.84 -29.99,-3.67 -25.00,-3.53 -20.00,-3.41 -15.00,-3.32 -10.00,-3.25 -5.00,-3.21 -1.50,-3.20"/>
    </edge>

    <junction id="acc_end" type="priority" x="200.00" y="1.60" incLanes="main_acc_0 main_acc_1" intLanes=":acc_end_0_0" shape="204.00,1.60 204.00,-1.60 200.97,-2.43 199.03,-3.97 197.79,-4.56 196.00,-4.80 196.00,1.60">
        <request index="0" response="0" foes="0" cont="0"/>
    </junction>
    <junction id="down" type="dead_end" x="650.00" y="1.60" incLanes="main_down_0" intLanes="" shape="650.00,-1.60 650.00,1.60"/>
    <junction id="join" type="priority" x="0.00" y="1.60" incLanes="ramp_0 main_up_0" intLanes=":join_0_0 :join_1_0" shape="1.50,1.60 1.50,-4.80 -1.50,-4.80 -1.50,1.60">
        <request index="0" response="00" foes="00" cont="0"/>
        <request index="1" response="00" foes="00" cont="0"/>
    </junction>
    <junction id="ramp_start" type="dead_end" x="-198.54" y="-24.07" incLanes="" intLanes="" shape="-198.87,-22.50 -198.21,-25.64"/>
    <junction id="up" type="dead_end" x="-300.00" y="1.60" incLanes="" intLanes="" shape="-300.00,1.60 -300.00,-1.60"/>

    <connection from="main_acc" to="main_down" fromLane="1" toLane="0" via=":acc_end_0_0" dir="s" state="M"/>
    <connection from="main_up" to="main_acc" fromLane="0" toLane="1" via=":join_1_0" dir="s" state="M"/>
    <connection from="ramp" to="main_acc" fromLane="0" toLane="0" via=":join_0_0" dir="s" state="M"/>

    <connection from=":acc_end_0" to="main_down" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":join_0" to="main_acc" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":join_1" to="main_acc" fromLane="0" toLane="1" dir="s" state="M"/>

</net>
