"""Result files side by side: what `demctl compare` prints and draws, from the same script
(client/plot/dem_compare.py, copied into this package as _compare.py when it is built)."""
import contextlib
import io
import json
from pathlib import Path
from typing import Iterable, Union


def compare(paths: Iterable[Union[str, Path]], out_dir: Union[str, Path] = ".") -> dict:
    """Compares result files: returns {"results": [one dict per file: "file", "label" (its job
    id), the scene as "spec.fill", "spec.roughness", ... and every /summary observable],
    "figures": [paths of the overlays written into out_dir]}. Raises ValueError for a file that
    is not a result file of this format, RuntimeError when a figure fails."""
    from . import _compare  # matplotlib, only when asked for

    paths = [str(p) for p in paths]
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = _compare.main([*paths, "-o", str(out_dir), "--json"])
    if code == 2:
        raise ValueError(err.getvalue().strip())
    if code != 0:
        raise RuntimeError(err.getvalue().strip() or "compare failed")
    return json.loads(out.getvalue())
