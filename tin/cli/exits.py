"""Exit codes of ``tin`` and the exception a command raises to exit with one.

0 success; 1 failure while running; 2 bad configuration or arguments; 130 interrupted.
"""

from __future__ import annotations

__all__ = [
    "EXIT_BROKEN_PIPE",
    "EXIT_CONFIG",
    "EXIT_FAILED",
    "EXIT_INTERRUPTED",
    "EXIT_OK",
    "Failure",
]

EXIT_OK, EXIT_FAILED, EXIT_CONFIG, EXIT_INTERRUPTED = 0, 1, 2, 130
EXIT_BROKEN_PIPE = 141  # 128 + SIGPIPE: what the shell reports for a command killed by it


class Failure(Exception):
    """Raised inside a command to exit with ``code`` after printing ``message``."""

    def __init__(self, code: int, message: str) -> None:
        self.code = code
        super().__init__(message)
