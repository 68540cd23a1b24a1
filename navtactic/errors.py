"""Exception types of navtactic: the library raises them, the CLI turns them into one sentence.

Every error a user can cause is a :class:`NavtacticError` whose message is one sentence; the CLI prints it
and exits with the error's ``exit_code``. The subclasses are there for callers (and tests) that must tell
errors apart by their type rather than by their text.
"""


class NavtacticError(Exception):
    """Bad input or an impossible request; the CLI prints the message and exits with code 2."""

    exit_code = 2


class NoRouteError(NavtacticError):
    """A valid question whose answer is 'there is no route'; the CLI exits with code 1."""

    exit_code = 1


class OptionError(NavtacticError):
    """A learner option that the learner does not take, or a value of the wrong type or range."""


class ScenarioError(NavtacticError):
    """A scenario file that cannot be read, or that names a key, value or combination the schema does not take."""


class PolicyFileError(NavtacticError):
    """A folder that holds no policy, a policy of another level or kind, or weights that do not load."""


class CheckpointError(NavtacticError):
    """No checkpoint to resume from, or one of another run, or one that cannot be read: a training can start
    afresh instead, which the batch runner does (saying so)."""


class ActionError(NavtacticError, ValueError):
    """An action an environment cannot take: of the wrong shape or type, out of a discrete action's
    range, or not finite (NaN or infinity); the message names the shape the environment takes."""


class EpisodeOverError(NavtacticError, RuntimeError):
    """A step after the episode ended (it was terminated or truncated) and before the next reset."""
