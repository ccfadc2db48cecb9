"""Errors of the renderer that a user can fix: one sentence naming the file or setting."""


class SubjectError(Exception):
    """The subject file is missing or malformed."""
