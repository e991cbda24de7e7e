<?xml version="1.0" encoding="UTF-8"?>

<net version="1.20" junctionCornerDetail="5" limitTurnSpeed="5.5000" xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/net_file.xsd">

    <location netOffset="0.0000,0.0000" convBoundary="-108.6800,-26.9350,518.4700,-13.9850" origBoundary="-108.6800,-26.9350,518.4700,-13.9850" projParameter="!"/>

    <edge id="dir1" from="dir1_begin" to="dir1_end" priority="1" spreadType="center">
        <lane id="dir1_0" index="0" speed="70.0000" length="627.1500" width="3.8000" shape="518.4700,-10.3100 -108.6800,-10.3100"/>
        <lane id="dir1_1" index="1" speed="70.0000" length="627.1500" width="3.7500" shape="518.4700,-14.0850 -108.6800,-14.0850"/>
        <lane id="dir1_2" index="2" speed="70.0000" length="627.1500" width="3.6000" shape="518.4700,-17.7600 -108.6800,-17.7600"/>
    </edge>
    <edge id="dir2" from="dir2_begin" to="dir2_end" priority="1" spreadType="center">
        <lane id="dir2_0" index="0" speed="70.0000" length="627.1500" width="3.8000" shape="-108.6800,-30.6100 518.4700,-30.6100"/>
        <lane id="dir2_1" index="1" speed="70.0000" length="627.1500" width="3.7500" shape="-108.6800,-26.8350 518.4700,-26.8350"/>
        <lane id="dir2_2" index="2" speed="70.0000" length="627.1500" width="3.6000" shape="-108.6800,-23.1600 518.4700,-23.1600"/>
    </edge>

    <junction id="dir1_begin" type="dead_end" x="518.4700" y="-13.9850" incLanes="" intLanes="" shape="518.4700,-19.5600 518.4700,-8.4100"/>
    <junction id="dir1_end" type="dead_end" x="-108.6800" y="-13.9850" incLanes="dir1_0 dir1_1 dir1_2" intLanes="" shape="-108.6800,-8.4100 -108.6800,-19.5600"/>
    <junction id="dir2_begin" type="dead_end" x="-108.6800" y="-26.9350" incLanes="" intLanes="" shape="-108.6800,-21.3600 -108.6800,-32.5100"/>
    <junction id="dir2_end" type="dead_end" x="518.4700" y="-26.9350" incLanes="dir2_0 dir2_1 dir2_2" intLanes="" shape="518.4700,-32.5100 518.4700,-21.3600"/>

</net>
