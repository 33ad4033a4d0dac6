"""Exceptions that the command line turns into a one-paragraph message and exit code 2."""


class UserInputError(ValueError):
    """Bad user input (a config key, a file, a flag): the message names it, the value, what is
    allowed and how to fix it. The CLI prints it without a traceback and exits with code 2."""


class SimulationUnstable(RuntimeError):
    """A run went unstable (NaN, inverted element, energy blow-up). The frames written before it
    are kept; the message says when, where and the likely cause."""
