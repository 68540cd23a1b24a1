"""Exception types of navtactic: the library raises them, the CLI turns them into one sentence."""


class NavtacticError(Exception):
    """Bad input or an impossible request; the CLI prints the message and exits with code 2."""

    exit_code = 2


class NoRouteError(NavtacticError):
    """A valid question whose answer is 'there is no route'; the CLI exits with code 1."""

    exit_code = 1
