"""The two levels in one drive: a tactical policy drives the ego through SUMO's traffic along the navigation route."""
