"""One exception family. The CLI turns them into exit codes in one place (astral.cli.app):
BadInput and its subclasses -> exit 2 (bad input, nothing written); ScanError and any other
AstralError -> exit 1 (the run could not go on)."""


class AstralError(Exception):
    """Base of every error astral raises on purpose."""


class BadInput(AstralError):
    """Bad command-line or library input that is not a scenario-file problem."""


def _cut(text, n):
    return text if len(text) <= n else f"{text[:n]}... ({len(text)} characters)"


class ScenarioError(BadInput):
    """Bad input: a list of (key path, message) problems in one file."""

    def __init__(self, path, problems):
        self.path = str(path)
        # bounded messages whatever the input: key paths and messages are cut (a 10k-character
        # key is quoted, not echoed)
        self.problems = [(_cut(str(k), 160), _cut(str(m), 800)) for k, m in problems]
        super().__init__(self.format())

    def format(self):
        lines = [f"{self.path}: {key}: {msg}" if key else f"{self.path}: {msg}"
                 for key, msg in self.problems]
        return "\n".join(lines)


class OptimizeInputError(BadInput, ValueError):
    """The optimize section asks for something that cannot be built (key, message)."""

    def __init__(self, key, msg):
        self.key = key
        super().__init__(msg)


class ScanError(AstralError, RuntimeError):
    """A scan that cannot start or had to stop (message says why and what to do)."""
