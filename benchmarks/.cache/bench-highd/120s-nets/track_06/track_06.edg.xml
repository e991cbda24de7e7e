<edges>
    <edge id="dir1" from="dir1_begin" to="dir1_end" numLanes="3" speed="70.00" priority="1" spreadType="center">
        <lane index="0" width="3.8000"/>
        <lane index="1" width="3.7500"/>
        <lane index="2" width="3.6000"/>
    </edge>
    <edge id="dir2" from="dir2_begin" to="dir2_end" numLanes="3" speed="70.00" priority="1" spreadType="center">
        <lane index="0" width="3.8000"/>
        <lane index="1" width="3.7500"/>
        <lane index="2" width="3.6000"/>
    </edge>
</edges>
