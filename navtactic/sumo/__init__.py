"""The two levels in one drive: the ego follows the navigation route through SUMO's traffic (:mod:`.drive`), driven
by SUMO's own models or by a tactical policy (:mod:`.tactical`)."""
