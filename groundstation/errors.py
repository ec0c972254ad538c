"""The error of a file the ground station reads: it names where (a line or an item) and which field."""

from __future__ import annotations


class FileFieldError(ValueError):
    """``location`` is e.g. "line 4" or "mission.items[2]", ``field`` the field; ``source`` the file."""

    def __init__(self, location: str, field_name: str, message: str, source: str = "") -> None:
        self.location = location
        self.field = field_name
        self.message = message
        self.source = source
        prefix = f"{source}: " if source else ""
        super().__init__(f"{prefix}{location}, field {field_name}: {message}")
