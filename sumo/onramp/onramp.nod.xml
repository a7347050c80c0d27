<nodes>
    <node id="up" x="-300.000" y="1.600" type="dead_end"/>
    <node id="join" x="0.000" y="1.600" type="priority"/>
    <node id="acc_end" x="200.000" y="1.600" type="priority"/>
    <node id="down" x="500.000" y="1.600" type="dead_end"/>
    <node id="ramp_start" x="-198.541" y="-24.068" type="dead_end"/>
</nodes>
