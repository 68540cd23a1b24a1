<?xml version="1.0" encoding="UTF-8"?>
<!-- Two ways from A to F: the short slow one over C, the long fast one over D. -->
<nodes>
    <node id="A" x="0" y="0" type="priority"/>
    <node id="B" x="100" y="0" type="priority"/>
    <node id="C" x="200" y="0" type="priority"/>
    <node id="D" x="100" y="150" type="priority"/>
    <node id="E" x="200" y="100" type="priority"/>
    <node id="F" x="300" y="100" type="priority"/>
</nodes>
