<?xml version="1.0" encoding="UTF-8"?>
<!-- ab: 3 lanes and a sidewalk (SUMO lane 0); bc: 3 lanes; cd: 2 lanes (the left lane of bc ends);
     bx: a one-lane ramp that leaves from the right; cx: a cycle path -->
<edges>
    <edge id="ab" from="A" to="B" numLanes="4" speed="30">
        <lane index="0" allow="pedestrian" width="2"/>
    </edge>
    <edge id="bc" from="B" to="C" numLanes="3" speed="25"/>
    <edge id="cd" from="C" to="D" numLanes="2" speed="20"/>
    <edge id="bx" from="B" to="X" numLanes="1" speed="15"/>
    <edge id="cx" from="C" to="X" numLanes="1" speed="5" allow="bicycle"/>
</edges>
