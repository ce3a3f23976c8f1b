"""Test helper: a child process whose files may not grow past a size (RLIMIT_FSIZE), a stand-in for a full disk."""

from __future__ import annotations

import resource
import signal


def limit_file_size(limit: int):
    """A ``preexec_fn`` for ``subprocess.run``: writes past ``limit`` bytes fail with EFBIG instead of killing the child."""
    def apply():
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))
    return apply
