"""The one error type of the master: it names the file, component and variable it is about."""

from __future__ import annotations


class MasterError(Exception):
    """A problem with the system, its files or a run, with the place it was found.

    ``str(error)`` reads ``file: component.variable: message`` with the parts that are known.
    """

    def __init__(
        self,
        message: str,
        *,
        file: str | None = None,
        component: str | None = None,
        variable: str | None = None,
    ) -> None:
        self.message = message
        self.file = file
        self.component = component
        self.variable = variable
        super().__init__(self.__str__())

    def __str__(self) -> str:
        where = []
        if self.file:
            where.append(str(self.file))
        if self.component and self.variable:
            where.append(f"{self.component}.{self.variable}")
        elif self.component:
            where.append(self.component)
        elif self.variable:
            where.append(self.variable)
        return ": ".join([*where, self.message])

    def as_dict(self) -> dict[str, str | None]:
        """The error as a JSON-ready dictionary (for summary.json)."""
        return {
            "message": self.message,
            "file": None if self.file is None else str(self.file),
            "component": self.component,
            "variable": self.variable,
        }
