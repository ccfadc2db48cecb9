"""The exception for the user's bad input: one sentence that names the file at fault."""


class InputError(Exception):
    """Bad input from the user (a missing or malformed file); the CLI exits with code 2."""
