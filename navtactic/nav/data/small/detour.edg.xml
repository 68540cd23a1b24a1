<?xml version="1.0" encoding="UTF-8"?>
<!-- a, b, c: 10 m/s; d, e: 30 m/s; out leaves at E. "bus" is a bus-only shortcut from B to E. -->
<edges>
    <edge id="a" from="A" to="B" numLanes="1" speed="10"/>
    <edge id="b" from="B" to="C" numLanes="2" speed="10"/>
    <edge id="c" from="C" to="E" numLanes="1" speed="10"/>
    <edge id="d" from="B" to="D" numLanes="1" speed="30"/>
    <edge id="e" from="D" to="E" numLanes="1" speed="30"/>
    <edge id="out" from="E" to="F" numLanes="1" speed="10"/>
    <edge id="bus" from="B" to="E" numLanes="1" speed="10" allow="bus"/>
</edges>
