"""Exception types of navtactic: the library raises them, the CLI turns them into one sentence."""


class NavtacticError(Exception):
    """Bad input or an impossible request; the CLI prints the message and exits with code 2."""

    exit_code = 2


class NoRouteError(NavtacticError):
    """A valid question whose answer is 'there is no route'; the CLI exits with code 1."""

    exit_code = 1


class ActionError(NavtacticError, ValueError):
    """An action an environment cannot take: of the wrong shape or type, out of a discrete action's
    range, or not finite (NaN or infinity); the message names the shape the environment takes."""


class EpisodeOverError(NavtacticError, RuntimeError):
    """A step after the episode ended (it was terminated or truncated) and before the next reset."""
