"""How the simulator's kernels are compiled: cached, and recompiled when any module they compile in changes."""

from __future__ import annotations

from navtactic.highway.sim import layout, observe, physics, spawn


def test_kernels_are_stamped_with_every_module_they_compile_in():
    """numba's cache would see only a kernel's own file change; the package's locator stamps each entry
    with every module whose code or constants the kernels compile in."""
    for kernel in (
        physics.simulate,
        observe.kinematics,
        observe.tactical,
        spawn.draw_vehicles,
        spawn.draw_corridor,
    ):
        assert isinstance(kernel._cache._impl.locator, layout.PackageCacheLocator)
        assert kernel._cache._impl.locator.get_source_stamp() == layout.source_stamp(layout.sources())
    names = {path.name for path in layout.sources()}
    kernels = {"layout.py", "exact.py", "streams.py", "road.py", "drivers.py", "physics.py", "observe.py", "spawn.py"}
    assert names == kernels | {"corridor.py"}  # the modules without kernels may change without a recompile


def test_the_stamp_follows_the_contents_of_every_file(tmp_path):
    a, b = tmp_path / "a.py", tmp_path / "b.py"
    a.write_text("x = 1\n")
    b.write_text("y = 2\n")
    first = layout.source_stamp([a, b])
    b.write_text("y = 20\n")
    assert layout.source_stamp([a, b]) != first
    b.write_text("y = 2\n")
    assert layout.source_stamp([a, b]) == first  # the contents decide, not the file's time
