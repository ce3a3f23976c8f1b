"""Write matplotlib figures atomically (PNG and PDF)."""

from __future__ import annotations

from pathlib import Path

from heli_cli.sinks.files import atomic_path


def save_figure(fig, target: Path, formats=("png", "pdf"), dpi: int = 130) -> list[Path]:
    """``target`` without suffix; one file per format, each written to a temp file then renamed."""
    import matplotlib.pyplot as plt

    written = []
    for fmt in formats:
        path = Path(target).with_suffix(f".{fmt}")
        with atomic_path(path) as tmp:
            fig.savefig(tmp, format=fmt, dpi=dpi)
        written.append(path)
    plt.close(fig)
    return written
