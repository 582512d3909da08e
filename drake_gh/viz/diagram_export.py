"""The wired diagram of a scenario as Graphviz (``.dot``) and, when Debian's
``graphviz`` is installed, rendered to SVG or PNG."""

import shutil
import subprocess
from pathlib import Path

from drake_gh.closed_loop import build_closed_loop
from drake_gh.scenario import Scenario


class DiagramExportError(RuntimeError):
    pass


class DiagramFormatError(DiagramExportError):
    """The output file's extension is not a format this exports (bad input)."""


def diagram_dot(scenario: Scenario, max_depth: int = 3) -> str:
    loop = build_closed_loop(scenario)
    return loop.diagram.GetGraphvizString(max_depth=max_depth)


def export_diagram(scenario: Scenario, out_path, max_depth: int = 3) -> list:
    """Writes ``out_path`` (.dot, .svg or .png); returns the files written."""
    from drake_gh.files import atomic_write, write_text

    out = Path(out_path)
    fmt = out.suffix.lstrip(".").lower()
    if fmt not in ("dot", "svg", "png"):
        raise DiagramFormatError(f"{out}: unknown picture format {fmt!r} (use .dot, .svg or .png)")
    dot_text = diagram_dot(scenario, max_depth)
    dot_path = out.with_suffix(".dot")
    write_text(dot_path, dot_text)
    if fmt == "dot":
        return [dot_path]
    exe = shutil.which("dot")
    if exe is None:
        raise DiagramExportError("rendering needs Graphviz's 'dot' (Debian package graphviz); "
                                 f"the Graphviz source is in {dot_path}")

    def render(tmp):
        subprocess.run([exe, f"-T{fmt}", str(dot_path), "-o", tmp], check=True,
                       capture_output=True)
    atomic_write(out, render)
    return [dot_path, out]
