"""scripts/latency_table.py's worst-case table: it reads the lines of `examples/latency.rs`
and the same-shape Pinocchio lines of `tools/pinocchio-bench/run` (native build only) and
replaces the README block between its markers."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path
from types import ModuleType

SCRIPT = Path(__file__).resolve().parents[2] / "scripts" / "latency_table.py"


def load() -> ModuleType:
    spec = importlib.util.spec_from_file_location("latency_table_script", SCRIPT)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)
    return module


OURS = """\
latency timer                              calls  1000000 p50     31 p99     41 p99.9     60 p99.99    110 max    35216 ns  p99.99/p50  3.55  rate@p99.99    9091 kHz
latency rnea/panda_arm                     calls  1000000 p50    400 p99    500 p99.9    700 p99.99   1000 max    90000 ns  p99.99/p50  2.50  rate@p99.99    1000 kHz
"""
PIN = """\
== panda.urdf
-- native
pinocchio_rnea_ns 1000.0
latency pinocchio_rnea                     calls  1000000 p50    900 p99   1100 p99.9   1500 p99.99   2000 max    50000 ns
-- lib
latency pinocchio_rnea                     calls  1000000 p50   5000 p99   6000 p99.9   7000 p99.99   8000 max    90000 ns
"""


def test_worst_case_table_from_harness_output(tmp_path: Path) -> None:
    t = load()
    ours, pin = tmp_path / "latency.txt", tmp_path / "pin.txt"
    ours.write_text(OURS)
    pin.write_text(PIN)
    rows = t.latency_lines(ours)
    assert [r[0] for r in rows] == ["timer", "rnea/panda_arm"]
    assert rows[1] == ("rnea/panda_arm", 1_000_000, 400, 500, 700, 1000, 90000)
    pin_rows = t.latency_lines(pin, native_only=True)
    assert pin_rows == [("pinocchio_rnea/panda", 1_000_000, 900, 1100, 1500, 2000, 50000)]
    text = t.worst_case_table(rows, pin_rows, "a test")
    line = next(x for x in text.splitlines() if "`rnea/panda_arm`" in x)
    # p99.99 / p50 = 2.50 and the loop rate at p99.99 = 1 / 1000 ns = 1,000 kHz.
    assert "| 2.50 |" in line and "1,000 kHz" in line
    assert "Pinocchio `rnea/panda` (C++, -march=native)" in text
    readme = tmp_path / "README.md"
    readme.write_text("a\n<!-- worst-case-table:begin -->\nold\n<!-- worst-case-table:end -->\nb\n")
    assert t.replace_between(readme, "worst-case-table", text)
    out = readme.read_text()
    assert "old" not in out and out.startswith("a\n") and out.endswith("b\n") and "rnea/panda_arm" in out
