"""Number and table formatting of the results page (markdown)."""

from __future__ import annotations

from pathlib import Path

from et_core.evaluate import EvalResult


def fmt_rate(result: EvalResult) -> str:
    """Success rate with its 95% Wilson interval."""
    lo, hi = result.success_ci95
    return f"{result.success_rate:.3f} [{lo:.3f}, {hi:.3f}]"


def fmt_sci(value: float) -> str:
    """``8.1×10^3`` (the paper's style) from 100 up, plain below."""
    if value == 0:
        return "0"
    if abs(value) >= 100:
        mantissa, exponent = f"{value:.1e}".split("e")
        return f"{mantissa}×10^{int(exponent)}"
    return f"{value:.3g}"


def fmt_cost(value: float) -> str:
    """The paper's style and, from 100 up, the plain value too."""
    return f"{fmt_sci(value)} ({value:.1f})" if abs(value) >= 100 else fmt_sci(value)


def table(header: list[str], rows: list[list[str]]) -> list[str]:
    """A markdown table and the blank line after it."""
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(row) + " |" for row in rows]
    return lines + [""]


def rel(path: Path, start: Path) -> str:
    """``path`` relative to ``start`` if it is under it, else as given."""
    try:
        return str(path.resolve().relative_to(start.resolve()))
    except ValueError:
        return str(path)
