"""The two kinds of failure burnbake reports, and the exit codes they map to.

Exit codes (documented once, here): 0 done, 1 a bake failed, 2 bad input or usage, and
128 + the signal for a run cancelled by SIGINT (130) or SIGTERM (143) (interrupt.exit_code).
"""

EXIT_OK = 0
EXIT_FAILED = 1
EXIT_BAD_INPUT = 2


class BurnbakeError(Exception):
    """A failure that is not the user's input: the bake could not complete (exit 1)."""

    exit_code = EXIT_FAILED


class InputError(BurnbakeError):
    """Bad input: a file, key or value that cannot be used (exit 2).

    ``where`` names the file (and the key inside it where there is one), ``message`` says what
    was expected; ``str()`` is the one line the CLI prints.
    """

    exit_code = EXIT_BAD_INPUT

    def __init__(self, where: str, message: str):
        self.where = quoted(str(where))
        self.message = message
        super().__init__(f"{self.where}: {message}")


def quoted(name: str) -> str:
    """``name`` as is, or, where it holds a newline or another control character (a file name
    may), quoted with them escaped: the message stays one line and says where the name ends."""
    if not any(ord(c) < 32 or ord(c) == 127 for c in name):
        return name
    escaped = name.encode("unicode_escape", "backslashreplace").decode("ascii")
    return "'" + escaped.replace("'", "\\'") + "'"


class TargetBusy(BurnbakeError):
    """Another writer holds the target's lock (exit 1: the job failed, the input is fine). Its
    message stands alone, ``out.usdc: another bake is writing this cache (...)``: the bake did
    not fail, it never started."""
