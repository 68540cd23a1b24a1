<?xml version="1.0" encoding="UTF-8"?>
<!-- Turn restriction: no left turn from b onto c at C. -->
<connections>
    <delete from="b" to="c"/>
</connections>
