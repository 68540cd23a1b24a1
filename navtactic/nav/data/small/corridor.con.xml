<?xml version="1.0" encoding="UTF-8"?>
<!-- SUMO lanes count from the right: ab's lanes 1-3 carry cars; bc lane 2 (the leftmost) ends at C -->
<connections>
    <connection from="ab" to="bc" fromLane="1" toLane="0"/>
    <connection from="ab" to="bc" fromLane="2" toLane="1"/>
    <connection from="ab" to="bc" fromLane="3" toLane="2"/>
    <connection from="ab" to="bx" fromLane="1" toLane="0"/>
    <connection from="bc" to="cd" fromLane="0" toLane="0"/>
    <connection from="bc" to="cd" fromLane="1" toLane="1"/>
</connections>
