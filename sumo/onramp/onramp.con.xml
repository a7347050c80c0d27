<connections>
    <connection from="main_up" to="main_acc" fromLane="0" toLane="1"/>
    <connection from="ramp" to="main_acc" fromLane="0" toLane="0"/>
    <connection from="main_acc" to="main_down" fromLane="1" toLane="0"/>
</connections>
