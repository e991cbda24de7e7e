<nodes>
    <node id="dir1_begin" x="518.470" y="-13.985"/>
    <node id="dir1_end" x="-108.680" y="-13.985"/>
    <node id="dir2_begin" x="-108.680" y="-26.935"/>
    <node id="dir2_end" x="518.470" y="-26.935"/>
</nodes>
