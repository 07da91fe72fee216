"""The error every user-facing layer raises (no bpy here)."""


class ReebError(ValueError):
    """A reason a Reeb operation cannot be done, worded for the user (operators report it as is)."""
