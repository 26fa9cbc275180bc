"""Write a test module's sources and build its dataset in a child process whose libraries take
other CPU kernels.

A stand-in for another machine: OpenBLAS's kernel is forced to an old one (Prescott, which no
current CPU defaults to) and torch to its plain C++ kernels, without MKL's and oneDNN's newer
instruction sets. The child imports the test module and calls its `write_sources(root)` and
`build_dataset(sources, out)`.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

from contract.compare import Comparison, compare_datasets

OTHER_KERNELS = {
    "OPENBLAS_CORETYPE": "Prescott",
    "ATEN_CPU_CAPABILITY": "default",
    "MKL_ENABLE_INSTRUCTIONS": "SSE4_2",
    "ONEDNN_MAX_CPU_ISA": "SSE41",
}
REPO = Path(__file__).resolve().parents[2]


def compare_with_other_kernels(test_module: str, built: Path, root: Path) -> Comparison:
    """`built` compared with `test_module`'s sources and build made again under `OTHER_KERNELS`
    in `root`; asserts that they are the same build within the tolerances."""
    subprocess.run([sys.executable, "-m", "tests.helpers.other_kernels", test_module, str(root), built.name],
                   env={**os.environ, **OTHER_KERNELS}, cwd=REPO, check=True)
    comparison = compare_datasets(built, root / built.name)
    assert comparison.same, comparison.problems
    return comparison


if __name__ == "__main__":
    import importlib

    module_name, root_text, dataset = sys.argv[1:]
    module, root = importlib.import_module(module_name), Path(root_text)
    (root / "sources").mkdir(parents=True)
    module.build_dataset(module.write_sources(root / "sources"), root / dataset)
