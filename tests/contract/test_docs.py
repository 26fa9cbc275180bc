"""The README's pandas-only reader runs on a real shard; docs/schema.md is generated."""

import re
import subprocess
import sys
from pathlib import Path

import pyarrow.parquet as pq

from contract.docs import schema_markdown
from contract.tables import PAIRS
from model.synthetic import SyntheticConfig, write_synthetic_dataset

REPO = Path(__file__).resolve().parents[2]
OUR_PACKAGES = ("motion", "contract", "loco3dfront", "sampaug", "model", "pipelines", "tests")


def _readme_example() -> str:
    text = (REPO / "README.md").read_text()
    block = re.search(r"<!-- pandas-example -->\s*```python\n(.*?)```\s*<!-- /pandas-example -->", text, re.S)
    assert block, "README.md lost its pandas example"
    return block.group(1)


def test_the_readme_reads_a_pairs_shard_with_pandas_alone(tmp_path):
    code = _readme_example()
    imported = set(re.findall(r"^(?:import|from) (\w+)", code, re.M))
    assert imported <= {"json", "sys", "numpy", "pandas", "pyarrow"} and not imported & set(OUR_PACKAGES)
    root = write_synthetic_dataset(tmp_path / "loco3dfront", SyntheticConfig(pairs_per_split=(2, 1, 1),
                                                                             shards_per_split=1))
    shard = next((root / "pairs").glob("train-*.parquet"))
    script = tmp_path / "read_pairs.py"
    script.write_text(code)
    done = subprocess.run([sys.executable, str(script), str(shard)], capture_output=True, text=True,
                          cwd=tmp_path, timeout=120)
    assert done.returncode == 0, done.stderr
    first = pq.read_table(shard).slice(0, 1).to_pylist()[0]
    assert done.stdout.split() == [first["sample_id"], f"({first['num_frames']},", "22,", "3)"]
    assert PAIRS.array(first, "joints_world").shape == (first["num_frames"], 22, 3)


def test_schema_docs_list_every_column():
    text = schema_markdown()
    for column in PAIRS.columns:
        assert f"| `{column.name}` |" in text
    assert "float[num_frames x 22 x 3]" in text and "double[4 x 4]" in text
