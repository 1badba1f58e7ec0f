"""Errors raised by gsh-fem for bad input (before any heavy work starts)."""


class InputError(ValueError):
    """Bad user input: names the culprit and the allowed range."""
