"""Write matplotlib figures atomically (PNG and PDF), at the size they were built (print size)."""

from __future__ import annotations

from pathlib import Path

from heli_cli.sinks.files import atomic_path


#: Resolution of raster formats (PNG) [dots per inch]; PDF and SVG are vector.
DPI = 200


def save_figure(fig, target: Path, formats=("png", "pdf"), dpi: int = DPI) -> list[Path]:
    """``target`` without suffix; one file per format, each written to a temp file then renamed.
    The figure keeps its size (no tight bounding box), so a 7 in figure prints at 7 in."""
    import matplotlib.pyplot as plt

    written = []
    for fmt in formats:
        path = Path(target).with_suffix(f".{fmt}")
        with atomic_path(path) as tmp:
            fig.savefig(tmp, format=fmt, dpi=dpi)
        written.append(path)
    plt.close(fig)
    return written
