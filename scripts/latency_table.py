#!/usr/bin/env python3
"""Build the README latency table from criterion's output.

usage: python3 scripts/latency_table.py [--criterion target/criterion] [--readme README.md]
                                        [--machine "text"] [--pinocchio FILE]
                                        [--worst-case FILE]

Reads the median (`median.point_estimate`, ns) of every benchmark in
target/criterion/<group>/<robot>/new/estimates.json, writes a markdown table (robot ×
algorithm, median ns) and, with --readme, replaces the text between the markers
`<!-- latency-table:begin -->` and `<!-- latency-table:end -->` in README.md.
--pinocchio takes the output of tools/pinocchio-bench/run saved to a file and adds
Pinocchio's `native` medians (RNEA, CRBA + Cholesky, frame Jacobian, Coriolis matrix, ...) as
extra rows, measured on the same machine; a criterion group of the same name as a Pinocchio
entry (`rnea`, `crba_cholesky`, `frame_jacobian`, `coriolis_matrix`) gets its ratio to it.
Ratios to `rnea` of the same robot are given for the algorithms that have a target.

--worst-case takes the output of `cargo run --release --example latency` saved to a file
(lines `latency NAME calls N p50 X p99 X p99.9 X p99.99 X max X ns ...`) and writes the
worst-case table (with the same-shape `latency pinocchio_rnea` line of the --pinocchio file's
native build, when present) between `<!-- worst-case-table:begin -->` and
`<!-- worst-case-table:end -->`.
"""
import argparse
import json
import pathlib
import re
import sys

RATIO_BASE = {  # algorithm -> the rnea entry it is compared with
    "rnea_high_order_by_differences": "rnea",
    "gravity_derivatives": "rnea",
    "rnea_high_order": "rnea",
    "gravity_cancellation": "rnea",
    "cancelling_pd": "rnea",
    "feedback_linearization": "rnea",
    "feedforward": "rnea",
    "quasi_static_pd": "rnea",
}
# Controller benches on `panda` use the 7-DoF arm: compare with rnea/panda_arm.
ARM_ROBOT = {"panda": "panda_arm"}
CONTROLLERS = {"gravity_cancellation", "cancelling_pd", "feedback_linearization", "feedforward", "quasi_static_pd"}


def read(criterion: pathlib.Path) -> dict:
    out = {}
    for est in sorted(criterion.glob("*/*/new/estimates.json")):
        group, robot = est.parts[-4], est.parts[-3]
        if group == "report" or robot == "report":
            continue
        data = json.loads(est.read_text())
        out[(group, robot)] = data["median"]["point_estimate"]
    return out


def pinocchio(path: pathlib.Path) -> dict:
    out, robot, build = {}, None, None
    for line in path.read_text().splitlines():
        if line.startswith("== "):
            robot = {"panda.urdf": "panda", "ur5_robot.urdf": "ur5", "ur5.urdf": "ur5"}.get(line[3:].strip(), line[3:].strip())
        elif line.startswith("-- "):
            build = line[3:].strip()
        else:
            m = re.match(r"pinocchio_(\w+)_ns\s+([0-9.eE+-]+)", line)
            if m and build == "native":
                out[(m.group(1), robot)] = float(m.group(2))
    return out


MAIN_ROBOTS = ["ur5", "panda", "panda_arm", "chain24"]
PIN_ALG = {"rnea": "rnea", "crba_cholesky": "crba_cholesky", "gravity": "gravity"}


def ratio_text(group: str, robot: str, ns: float, med: dict, pin: dict) -> str:
    base = RATIO_BASE.get(group)
    if base:
        ref_robot = ARM_ROBOT.get(robot, robot) if group in CONTROLLERS else robot
        ref = med.get((base, ref_robot))
        if ref:
            return f" ({ns / ref:.1f}× rnea)"
    if (group, robot) in pin:
        return f" ({ns / pin[(group, robot)]:.2f}× Pinocchio)"
    return ""


def table(med: dict, pin: dict, machine: str) -> str:
    groups = sorted({g for g, r in med if r in MAIN_ROBOTS}, key=lambda g: (g != "rnea", g))
    head = "| algorithm | " + " | ".join(MAIN_ROBOTS) + " |"
    rows = [head, "|---|" + "---:|" * len(MAIN_ROBOTS)]
    for g in groups:
        cells = []
        for r in MAIN_ROBOTS:
            ns = med.get((g, r))
            cells.append("" if ns is None else f"{ns:,.0f}{ratio_text(g, r, ns, med, pin)}")
        rows.append(f"| `{g}` | " + " | ".join(cells) + " |")
    for alg in sorted({a for a, _ in pin}):
        cells = [f"{pin[(alg, r)]:,.0f}" if (alg, r) in pin else "" for r in MAIN_ROBOTS]
        rows.append(f"| Pinocchio `{alg}` (C++, -march=native) | " + " | ".join(cells) + " |")
    other = sorted((g, r, ns) for (g, r), ns in med.items() if r not in MAIN_ROBOTS)
    rows2 = ["| benchmark | median [ns] |", "|---|---:|"]
    rows2 += [f"| `{g}/{r}` | {ns:,.0f} |" for g, r, ns in other]
    return (
        f"Measured on {machine}. Median ns per call; in parentheses the ratio to `rnea` of the same "
        "robot (controllers on `panda` use the 7-DoF arm and are compared with `rnea/panda_arm`) "
        "or to Pinocchio's C++ on the same machine.\n\n"
        + "\n".join(rows)
        + "\n\nSingle-joint and other benchmarks:\n\n"
        + "\n".join(rows2)
        + "\n"
    )


LAT = re.compile(
    r"latency\s+(\S+)\s+calls\s+(\d+)\s+p50\s+(\d+)\s+p99\s+(\d+)\s+p99\.9\s+(\d+)\s+p99\.99\s+(\d+)\s+max\s+(\d+)"
)


def latency_lines(path: pathlib.Path, native_only: bool = False) -> list:
    """(name, calls, p50, p99, p99.9, p99.99, max) of every `latency` line (of the `-- native`
    sections only, with native_only, for the Pinocchio file)."""
    out, build, robot = [], None, None
    for line in path.read_text().splitlines():
        if line.startswith("== "):
            robot = line[3:].strip().removesuffix(".urdf")
        elif line.startswith("-- "):
            build = line[3:].strip()
        m = LAT.match(line.strip())
        if m and (not native_only or build == "native"):
            name = m.group(1)
            if native_only:
                name = f"{name}/{robot}"
            out.append((name, *(int(x) for x in m.groups()[1:])))
    return out


def worst_case_table(rows: list, pin_rows: list, machine: str) -> str:
    head = [
        "| call | calls | p50 | p99 | p99.9 | p99.99 | max | p99.99 / p50 | loop rate at p99.99 |",
        "|---|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for name, calls, p50, p99, p999, p9999, mx in rows + pin_rows:
        label = f"Pinocchio `{name.removeprefix('pinocchio_')}` (C++, -march=native)" if name.startswith("pinocchio_") else f"`{name}`"
        rate = f"{1e6 / p9999:,.0f} kHz" if p9999 > 0 else ""
        head.append(
            f"| {label} | {calls:,} | {p50:,} | {p99:,} | {p999:,} | {p9999:,} | {mx:,} | {p9999 / max(p50, 1):.2f} | {rate} |"
        )
    return (
        f"Measured on {machine}. Nanoseconds per single call, the two clock reads around it "
        "included (the `timer` rows: an empty call).\n\n" + "\n".join(head) + "\n"
    )


def replace_between(readme: pathlib.Path, name: str, text: str) -> bool:
    src = readme.read_text()
    begin, end = f"<!-- {name}:begin -->", f"<!-- {name}:end -->"
    if begin not in src or end not in src:
        print(f"{readme} has no {name} markers", file=sys.stderr)
        return False
    head, rest = src.split(begin, 1)
    _, tail = rest.split(end, 1)
    readme.write_text(head + begin + "\n" + text + end + tail)
    return True


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--criterion", default="target/criterion")
    ap.add_argument("--readme")
    ap.add_argument("--machine", default="this machine")
    ap.add_argument("--pinocchio")
    ap.add_argument("--worst-case")
    a = ap.parse_args()
    med = read(pathlib.Path(a.criterion))
    if not med:
        print(f"no criterion results under {a.criterion}: run `cargo bench` first", file=sys.stderr)
        return 1
    pin = pinocchio(pathlib.Path(a.pinocchio)) if a.pinocchio else {}
    text = table(med, pin, a.machine)
    if a.readme and not replace_between(pathlib.Path(a.readme), "latency-table", text):
        return 1
    print(text)
    if a.worst_case:
        rows = latency_lines(pathlib.Path(a.worst_case))
        if not rows:
            print(f"no `latency` lines in {a.worst_case}", file=sys.stderr)
            return 1
        pin_rows = latency_lines(pathlib.Path(a.pinocchio), native_only=True) if a.pinocchio else []
        wc = worst_case_table(rows, pin_rows, a.machine)
        if a.readme and not replace_between(pathlib.Path(a.readme), "worst-case-table", wc):
            return 1
        print(wc)
    return 0


if __name__ == "__main__":
    sys.exit(main())
