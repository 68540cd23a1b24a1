"""The options of the navigation level's Q-learning router, with their defaults (the model the registry names)."""

from __future__ import annotations

from typing import Annotated

from navtactic.options import Options, number, whole, word


class QLearningOptions(Options):
    """The thesis's tabular Q-learning router (:class:`~navtactic.nav.qlearning.QRouter`)."""

    gamma: Annotated[int | float, number(least=0, most=1)] = 0.8
    max_steps: Annotated[int, whole(least=1)] = 500
    epochs: Annotated[int, whole(least=1)] = 1
    discount: Annotated[str, word("cost", "step")] = "cost"
    """``cost``: γ per mean arc cost (the discount follows the metric); ``step``: γ per step (the thesis)."""
