"""Who drives the SUMO ego: a saved highway policy or a highway baseline, as a
:class:`~navtactic.sumo.tactical.TacticalEgo` (a module of its own: it reads the registry, which lists the sumo
level, which drives a TacticalEgo)."""

from __future__ import annotations

from navtactic.errors import NavtacticError
from navtactic.sumo.tactical import TacticalEgo


def controller(policy_dir: str | None, baseline: str, seed: int) -> TacticalEgo:
    """The tactical controller of a saved highway policy (``policy_dir``) or of a highway baseline that reads the
    road (``idm``, ``lane``); a policy of another level, or a baseline that is not such a driver, is refused."""
    from navtactic.highway.drivers import Driver
    from navtactic.highway.evaluation import interface, policy_task
    from navtactic.registry import learner, load_policy

    if policy_dir is not None:
        policy, sidecar = load_policy(policy_dir, "highway")
        _, overrides = policy_task(sidecar, "corridor")
        return TacticalEgo(policy, interface(overrides), seed, str(sidecar.get("kind", "policy")))
    made = learner("highway", baseline).make if baseline else None
    driver = made() if made is not None else None
    if not isinstance(driver, Driver):
        raise NavtacticError(f"{baseline!r} is not a highway baseline that drives from the road; use idm or lane.")
    return TacticalEgo(driver, {}, seed, baseline)
