"""Routing on a road network as a level of the batch runner, and its routers in the registry.

An experiment's ``env`` is a SUMO network, a routing query (``from``, ``to``), the metric, closures and the
vehicle class (:class:`NavigationEnv`); its ``eval`` adds queries between random edges. The exact searches
(A*, ALT, Dijkstra) are baselines that train nothing; the thesis's Q-learning router trains inside each
query (its ``budget``: training epochs). An evaluation row is one query: found, cost, A*'s optimal cost, the
ratio, the nodes settled.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any, Literal

from pydantic import ConfigDict, Field

from navtactic.level import Learner, Level, Seed, Settings, flag, number
from navtactic.nav.options import QLearningOptions

if TYPE_CHECKING:
    from navtactic.nav.graph import RoadGraph
    from navtactic.nav.router import Closures


class NavigationEnv(Settings):
    net: str
    from_: str = Field(alias="from")
    to: str
    metric: Literal["time", "length"] = "time"
    closures: list[str] = Field(default_factory=list)
    """Closed edges, lanes (``EDGE_INDEX``) or junctions (``junction:ID``)."""
    vclass: str = "passenger"

    model_config = ConfigDict(extra="forbid", frozen=True, populate_by_name=True)


class EvalNavigation(Settings):
    random_queries: Annotated[int, Field(ge=0, le=10_000)] = 0
    """Routing queries between random edges, drawn with ``seed``, after the one from ``from`` to ``to``."""
    seed: Seed = 0


LEARNERS = (
    Learner("navigation", "astar", "router", "A*, exact"),
    Learner("navigation", "alt", "router", "A* with landmarks, exact"),
    Learner("navigation", "dijkstra", "router", "Dijkstra, exact"),
    Learner(
        "navigation",
        "qlearning",
        "learner",
        "the thesis's tabular Q-learning router, trained in each query",
        QLearningOptions,
        "epochs",
    ),
)

TASK_KEYS = ("net", "from", "to", "metric", "closures", "vclass")


def navigation_setup(task: dict) -> tuple[RoadGraph, Closures]:
    """The compiled network and the closures of a navigation task; unknown networks, edges or closures refused."""
    from navtactic.nav.graph import load_graph
    from navtactic.nav.router import Closures

    graph = load_graph(task["net"], task["vclass"])
    graph.edge(task["from"], "start edge")
    graph.edge(task["to"], "target edge")
    return graph, Closures.parse(task["closures"], graph)


def random_queries(graph, router, closures, first: tuple[str, str], extra: int, seed: int) -> list:
    """The experiment's query, then ``extra`` random (start, target) pairs that A* can route, drawn with ``seed``."""
    import numpy as np

    from navtactic.errors import NoRouteError

    queries = [first]
    rng = np.random.default_rng(seed)
    usable = np.flatnonzero(graph.usable)
    for _ in range(50 * extra):
        if len(queries) > extra:
            break
        s, t = (graph.edge_ids[i] for i in rng.choice(usable, size=2, replace=False))
        try:
            router.route(s, t, "astar", closures)
        except NoRouteError:
            continue
        queries.append((s, t))
    return queries


class NavigationLevel(Level):
    name = "navigation"
    policy_level = "navigation"
    about = "routing on a SUMO road network: exact searches and the thesis's Q-learning router"
    env_model = NavigationEnv
    eval_model = EvalNavigation
    metrics = [
        ("route_found", "route found", flag("found"), True),
        ("optimal_rate", "at A*'s cost (of found)", flag("optimal"), True),
        ("cost_ratio", "cost / A*'s cost", number("cost_ratio"), False),
        ("settled", "nodes settled", number("settled"), False),
    ]

    def task(self, env: dict) -> dict:
        """The network, route end points, metric, closures and vehicle class of a navigation experiment."""
        return {
            "net": env["net"],
            "from": env["from"],
            "to": env["to"],
            "metric": env["metric"],
            "closures": sorted(env["closures"]),
            "vclass": env["vclass"],
        }

    def train_inputs(self, env: dict, learner: Learner, budget: int | None, options: dict, seed: int) -> dict:
        if budget is not None:
            options[learner.budget] = budget
        return {"level": "navigation", **self.task(env), "algo": learner.name, "options": options, "seed": seed}

    def baseline_inputs(self, env: dict, algo: str) -> dict:
        return {"level": "navigation", "algo": algo, **self.task(env)}

    def environments(self, task: dict) -> list[dict]:
        return [{k: task[k] for k in TASK_KEYS}]

    def check_environment(self, environment: dict) -> None:
        from navtactic.errors import NavtacticError

        try:
            navigation_setup(environment)
        except NavtacticError as exc:
            raise NavtacticError(f"(net {environment['net']}): {str(exc).rstrip('.')}.") from None

    def resolve(self, learner: Learner, train: dict) -> dict:
        options = learner.options.resolve(train["options"], learner.name)
        return {"options": {**options, "metric": train["metric"], "seed": train["seed"]}}

    def train(self, learner: Learner, train: dict, out: Path, resume: bool = False) -> None:
        raise NotImplementedError("the Q-learning router trains inside each query")

    def evaluate(
        self,
        learner: Learner,
        seed: int | None,
        train: dict | None,
        evaluation: dict,
        policy: Any,
        sidecar: dict | None,
    ) -> list[dict]:
        from navtactic.errors import NoRouteError
        from navtactic.nav.router import Router

        task = train or evaluation["baseline"]
        graph, closures = navigation_setup(task)
        exact = Router(graph, task["metric"])
        queries = random_queries(
            graph, exact, closures, (task["from"], task["to"]), evaluation["random_queries"], evaluation["seed"]
        )
        if learner.trains:
            from navtactic.nav.qlearning import QRouter

            assert seed is not None  # a learner's cell has a seed
            q = QRouter(graph, task["metric"], seed=seed, **task["options"])

            def plan(s: str, t: str):
                return q.route(s, t, closures)
        else:

            def plan(s: str, t: str):
                return exact.route(s, t, learner.name, closures)

        rows = []
        for i, (s, t) in enumerate(queries):
            try:
                optimal = exact.route(s, t, "astar", closures).cost
            except NoRouteError:
                optimal = None
            try:
                r = plan(s, t)
                found, cost, edges, settled = True, float(r.cost), len(r.edges), int(r.settled)
            except NoRouteError:
                found, cost, edges, settled = False, None, None, None
            ratio = None if cost is None or not optimal else cost / optimal
            rows.append(
                {
                    "episode": i,
                    "from": s,
                    "to": t,
                    "found": found,
                    "cost": cost,
                    "optimal_cost": optimal,
                    "cost_ratio": ratio,
                    "optimal": None if ratio is None else bool(ratio <= 1 + 1e-9),
                    "edges": edges,
                    "settled": settled,
                }
            )
        return rows


NAVIGATION = NavigationLevel()
for _entry in LEARNERS:
    NAVIGATION.add(_entry)
LEVELS = (NAVIGATION,)
