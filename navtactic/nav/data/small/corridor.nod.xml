<?xml version="1.0" encoding="UTF-8"?>
<!-- a straight corridor A-B-C-D with a lane drop at C, and a ramp from B to X -->
<nodes>
    <node id="A" x="0" y="0"/>
    <node id="B" x="400" y="0"/>
    <node id="C" x="700" y="0"/>
    <node id="D" x="1200" y="0"/>
    <node id="X" x="700" y="-200"/>
</nodes>
