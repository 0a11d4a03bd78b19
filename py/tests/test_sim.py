"""flexjoint.simulate / scenarios / read_mcap: the papers' experiments from Python."""

from __future__ import annotations

import _thread
import json
import threading
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import flexjoint as fj

FIELDS = ("q", "dq", "theta", "dtheta", "tau", "stiffness", "tau_j", "dtau_j")


def check_layout(r: dict[str, Any]) -> None:
    n = r["t"].shape[0]
    assert r["t"].ndim == 1 and n > 0
    nv = r["q"].shape[1]
    assert len(r["joint_names"]) == nv
    for f in FIELDS:
        a = r[f]
        assert a.dtype == np.float64 and a.ndim == 2 and a.shape[0] == n, f
    assert r["dq"].shape == r["q"].shape
    assert r["dtheta"].shape == r["theta"].shape
    assert r["tau_j"].shape == r["dtau_j"].shape == r["stiffness"].shape  # one per spring
    if "twin_t" in r:
        for f in FIELDS:
            assert r[f"twin_{f}"].shape == r[f].shape
    if "ref_t" in r:
        assert r["ref_q"].shape == (r["ref_t"].shape[0], nv)
        assert r["ref_dq"].shape == r["ref_q"].shape
    assert np.all(np.diff(r["t"]) > 0)


def test_elastic_cancel_reproduces_the_twin() -> None:
    r = fj.simulate("elastic-cancel")
    check_layout(r)
    assert float(np.max(np.abs(r["q"] - r["twin_q"]))) < 1e-6
    s = r["summary"]
    assert s["passed"] is True
    assert s["scenario"] == "elastic-cancel" == r["scenario"]
    assert s["check"] == "max_link_error" and s["value"] < 1e-6
    assert isinstance(s["criterion"], str) and isinstance(s["figures"], dict)
    assert s["t_end"] == pytest.approx(10.0) and s["steps"] == 100_000
    assert r["t"][-1] == pytest.approx(10.0)
    assert s["text"].startswith("elastic-cancel: max_link_error=")
    # Fig. 1(b): the motor positions differ although the links coincide
    assert float(np.max(np.abs(r["theta"] - r["twin_theta"]))) > 1e-3


def test_link_gravity_only_shows_an_error() -> None:
    r = fj.simulate("elastic-cancel-link-gravity", duration=5.0)
    assert float(np.max(np.abs(r["q"] - r["twin_q"]))) > 1e-3


def test_scenarios_list() -> None:
    names = [n for n, _ in fj.scenarios()]
    assert names[:2] == ["elastic-cancel", "elastic-cancel-link-gravity"]
    assert len(set(names)) == len(names)
    for name, description in fj.scenarios():
        assert isinstance(description, str) and description
        info = fj.scenario_info(name)
        assert info["name"] == name and info["duration"] > 0 and info["dt"] > 0
    assert fj.scenario_info("panda-elastic-fl")["control_period"] == pytest.approx(1e-3)


@pytest.mark.parametrize("name", [n for n, _ in fj.scenarios()])
def test_every_scenario_runs(name: str) -> None:
    r = fj.simulate(name, duration=0.2)
    check_layout(r)
    assert r["summary"]["scenario"] == name
    assert r["summary"]["t_end"] == pytest.approx(0.2)
    assert r["t"][-1] == pytest.approx(0.2)


def test_options() -> None:
    r = fj.simulate("elastic-cancel", duration=0.1, dt=1e-4, log_period=1e-2)
    assert r["t"].shape == (11,)
    s = fj.simulate("elastic-cancel", duration=0.1, mode="sampled", control_period=1e-3)
    assert s["summary"]["steps"] == 1000
    c = fj.simulate("panda-elastic-fl", duration=0.05, mode="continuous")
    assert c["q"].shape[1] == 7
    fj.simulate("elastic-cancel", duration=0.05, control_period=1e-3)  # implies sampled


def test_bad_arguments() -> None:
    with pytest.raises(ValueError, match="unknown scenario `no-such-scenario`"):
        fj.simulate("no-such-scenario")
    with pytest.raises(ValueError):
        fj.scenario_info("no-such-scenario")
    with pytest.raises(ValueError, match="mode"):
        fj.simulate("elastic-cancel", duration=0.1, mode="fast")
    with pytest.raises(ValueError, match="control_period"):
        fj.simulate("elastic-cancel", duration=0.1, mode="continuous", control_period=1e-3)
    with pytest.raises(ValueError, match="invalid option"):
        fj.simulate("elastic-cancel", duration=0.1, dt=-1.0)
    with pytest.raises(ValueError, match="invalid option"):
        fj.simulate("elastic-cancel", duration=0.1, mode="sampled", control_period=1.5e-4)


def test_hold_option() -> None:
    with pytest.raises(ValueError, match="hold"):
        fj.simulate("elastic-cancel", duration=0.1, mode="sampled", hold="midpoint")
    # the predictive hold needs the sampled mode (elastic-cancel is continuous by default)
    with pytest.raises(ValueError, match="hold"):
        fj.simulate("elastic-cancel", duration=0.1, hold="predictive")
    with pytest.raises(ValueError, match="hold"):
        fj.simulate("elastic-cancel", duration=0.1, mode="continuous", hold="predictive")
    errors = {}
    for hold in (None, "zoh", "predictive"):
        r = fj.simulate(
            "elastic-cancel", duration=2.0, mode="sampled", control_period=1e-3, hold=hold
        )
        errors[hold] = float(np.max(np.abs(r["q"] - r["twin_q"])))
        assert r["summary"]["value"] >= errors[hold]
    assert errors[None] == errors["zoh"]
    # held at 1 ms the cancellation is first order (~1.6e-5 rad) with zero-order hold and
    # second order (~1.7e-9 rad) with the predictive hold
    assert errors["zoh"] > 1e-6
    assert errors["predictive"] < 1e-3 * errors["zoh"]
    assert errors["predictive"] < 1e-7


def test_mcap_written_and_read_back(tmp_path: Path) -> None:
    path = tmp_path / "run.mcap"
    r = fj.simulate("elastic-cancel", duration=0.5, mcap=path)
    assert path.is_file() and path.stat().st_size > 0
    back = fj.read_mcap(path)
    check_layout(back)
    assert back["summary"] is None and back["truncated"] is None
    assert back["scenario"] == "elastic-cancel"
    assert back["joint_names"] == r["joint_names"]
    for key in ["t", *FIELDS, "twin_t", *(f"twin_{f}" for f in FIELDS)]:
        np.testing.assert_array_equal(back[key], r[key], err_msg=key)
    topics = back["topics"]
    assert {"/robot", "/twin", "/joint_states"} <= set(topics)
    assert topics["/joint_states"]["schema_name"] == "foxglove.JointStates"
    assert topics["/robot"]["message_count"] == r["t"].shape[0]
    assert topics["/robot"]["message_encoding"] == "json"
    # lenient reading of a complete file gives the same
    np.testing.assert_array_equal(fj.read_mcap(str(path), lenient=True)["q"], r["q"])


def test_mcap_with_reference(tmp_path: Path) -> None:
    path = tmp_path / "fl.mcap"
    r = fj.simulate("elastic-fl", duration=0.3, mcap=path)
    back = fj.read_mcap(path)
    assert "/reference" in back["topics"]
    np.testing.assert_array_equal(back["ref_q"], r["ref_q"])
    np.testing.assert_array_equal(back["ref_t"], r["ref_t"])
    # a reference has no joint torque: its empty fields are left out
    assert "ref_tau_j" not in r and "ref_dtau_j" not in back


def test_mcap_readable_by_the_mcap_package(tmp_path: Path) -> None:
    reader_mod = pytest.importorskip("mcap.reader")
    path = tmp_path / "run.mcap"
    r = fj.simulate("elastic-cancel", duration=0.2, mcap=path)
    topics: dict[str, str] = {}
    counts: dict[str, int] = {}
    first_joint_states: Any = None
    with open(path, "rb") as f:
        reader = reader_mod.make_reader(f)
        for schema, channel, message in reader.iter_messages():
            topics[channel.topic] = schema.name if schema is not None else ""
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
            if channel.topic == "/joint_states" and first_joint_states is None:
                first_joint_states = json.loads(message.data)
                assert message.log_time == 0
    assert topics["/robot"] == "flexjoint.Sample"
    assert topics["/twin"] == "flexjoint.Sample"
    assert topics["/joint_states"] == "foxglove.JointStates"
    assert counts["/robot"] == counts["/twin"] == counts["/joint_states"] == r["t"].shape[0]
    assert first_joint_states["joints"][0]["name"] == r["joint_names"][0]
    assert first_joint_states["timestamp"] == {"sec": 0, "nsec": 0}


def test_read_mcap_errors(tmp_path: Path) -> None:
    with pytest.raises(FileNotFoundError):
        fj.read_mcap(tmp_path / "missing.mcap")
    with pytest.raises(OSError):
        fj.read_mcap(tmp_path)
    bad = tmp_path / "bad.mcap"
    bad.write_bytes(b"this is not an mcap file at all")
    with pytest.raises(fj.FlexError, match="MCAP"):
        fj.read_mcap(bad)


def test_unwritable_mcap_is_os_error(tmp_path: Path) -> None:
    with pytest.raises(OSError):
        fj.simulate("elastic-cancel", duration=0.1, mcap=tmp_path / "no" / "such" / "dir.mcap")


def test_gil_released_during_simulate() -> None:
    """A thread runs a simulation while the main thread keeps executing Python."""
    result: dict[str, Any] = {}

    def run() -> None:
        result["r"] = fj.simulate("elastic-pd", duration=20.0)

    worker = threading.Thread(target=run)
    ticks = 0
    start = time.perf_counter()
    worker.start()
    while worker.is_alive():
        ticks += 1
        sum(range(100))
    elapsed = time.perf_counter() - start
    worker.join()
    assert result["r"]["summary"]["scenario"] == "elastic-pd"
    assert elapsed > 0.05, "the run was too short to tell"
    # With the GIL held for the whole run the loop could not advance while it lasted.
    assert ticks > 1000, f"main thread made only {ticks} iterations in {elapsed:.2f} s"


def test_parallel_runs_agree() -> None:
    serial = fj.simulate("elastic-fl", duration=0.5)
    results: list[dict[str, Any]] = []
    lock = threading.Lock()

    def run() -> None:
        r = fj.simulate("elastic-fl", duration=0.5)
        with lock:
            results.append(r)

    threads = [threading.Thread(target=run) for _ in range(3)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert len(results) == 3
    for r in results:
        np.testing.assert_array_equal(r["q"], serial["q"])


def test_ctrl_c_stops_the_run_and_finishes_the_file(tmp_path: Path) -> None:
    """KeyboardInterrupt during simulate: the run stops and the MCAP file is finished."""
    path = tmp_path / "interrupted.mcap"

    def interrupt_when_running() -> None:
        deadline = time.monotonic() + 30.0
        while not path.exists() and time.monotonic() < deadline:
            time.sleep(0.005)
        time.sleep(0.2)
        _thread.interrupt_main()

    trigger = threading.Thread(target=interrupt_when_running)
    trigger.start()
    start = time.perf_counter()
    try:
        with pytest.raises(KeyboardInterrupt):
            fj.simulate("elastic-pd", dt=1e-5, mcap=path)  # ~10+ s if not interrupted
    finally:
        trigger.join()
    assert time.perf_counter() - start < 8.0
    back = fj.read_mcap(path)  # complete (finished) file, not only a lenient read
    assert back["t"].shape[0] > 0 and back["t"][-1] < 40.0


@pytest.mark.parametrize(
    "name",
    ["cubic-cancel", "vsa-cubic-cancel", "vsa2-cancel", "antagonistic-cancel", "vsa-fl"],
)
def test_papers_checks_hold(name: str) -> None:
    """The full-length runs of the other experiments of DESIGN §5 pass their checks."""
    if name not in dict(fj.scenarios()):
        pytest.skip(f"scenario {name} is not available in this build")
    r = fj.simulate(name)
    check_layout(r)
    assert r["summary"]["passed"], r["summary"]["text"]
    if "twin_q" in r:
        assert float(np.max(np.abs(r["q"] - r["twin_q"]))) < 1e-6
    if name.startswith("vsa") and "twin_q" in r:
        # two motors per joint (all first motors, then all second motors), sigma_t == sigma_t0
        nv = r["q"].shape[1]
        assert r["theta"].shape[1] == 2 * nv and r["stiffness"].shape[1] == 2 * nv
        sigma_t = r["stiffness"][:, :nv] + r["stiffness"][:, nv:]
        sigma_t0 = r["twin_stiffness"][:, :nv] + r["twin_stiffness"][:, nv:]
        assert float(np.max(np.abs(sigma_t - sigma_t0))) < 1e-6
        assert float(np.ptp(sigma_t)) > 1.0  # the stiffness does vary (Fig. 7b)


def test_mcap_options(tmp_path: Path) -> None:
    o = fj.McapOptions()
    assert (o.chunk_size, o.flush_interval, o.flush_every) == (32768, 0.1, None)
    assert (o.compression, o.joint_states, o.sync_on_finish) == ("zstd", True, True)
    opts = fj.McapOptions(
        chunk_size=4096,
        flush_interval=None,
        flush_every=100,
        compression="none",
        joint_states=False,
        sync_on_finish=False,
    )
    assert "compression='none'" in repr(opts) and "flush_interval=None" in repr(opts)
    path = tmp_path / "opts.mcap"
    r = fj.simulate("elastic-cancel", duration=0.2, mcap=path, mcap_options=opts)
    back = fj.read_mcap(path)
    np.testing.assert_array_equal(back["q"], r["q"])
    assert "/joint_states" not in back["topics"]
    lz4 = tmp_path / "lz4.mcap"
    fj.simulate("elastic-cancel", duration=0.1, mcap=lz4, mcap_options=fj.McapOptions(compression="lz4"))
    assert "/joint_states" in fj.read_mcap(lz4)["topics"]
    with pytest.raises(ValueError, match="compression"):
        fj.McapOptions(compression="gzip")
    with pytest.raises(ValueError, match="chunk_size"):
        fj.McapOptions(chunk_size=0)
    with pytest.raises(ValueError, match="flush_interval"):
        fj.McapOptions(flush_interval=-1.0)
    with pytest.raises(ValueError, match="mcap_options"):
        fj.simulate("elastic-cancel", duration=0.1, mcap_options=opts)
