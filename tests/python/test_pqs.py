"""The `pqs` wheel as a user gets it: maps, filters, replay, simulation, errors, stubs' claims.

Run by tests/python/wheel.sh in a fresh virtual environment with the built wheel installed.
"""

import csv
import json
import math
import re
import subprocess
import sys
import threading
import time

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import pqs
from conftest import MAP, ROOT, pqs_bin, run_cli
from numpy_pqs import NumpyFilter


def cli_error(proc):
    """The message of the CLI's `error: ` line."""
    lines = [l for l in proc.stderr.splitlines() if l.startswith("error: ")]
    assert lines, proc.stderr
    return lines[-1][len("error: ") :]


def assert_within(part, whole, where="report"):
    """Every key of `part` is in `whole` with the same value (recursively for dicts)."""
    assert isinstance(whole, dict), where
    for k, v in part.items():
        assert k in whole, f"{where}.{k}"
        if isinstance(v, dict):
            assert_within(v, whole[k], f"{where}.{k}")
        else:
            assert whole[k] == v, f"{where}.{k}"


def trajectory(n=120):
    """Poses on a loop about the landmarks, facing along it (camera looks left, inwards)."""
    t = np.linspace(0.0, 2.0 * math.pi, n, endpoint=False)
    cx, cy, r = 1.5, 1.2, 3.6
    return [(cx + r * math.cos(a), cy + r * math.sin(a), a + math.pi / 2) for a in t]


# --- the map ---------------------------------------------------------------------------


def test_map_regions_and_landmarks(three_boxes):
    m = three_boxes
    assert m.name == "three-boxes"
    assert [l["id"] for l in m.landmarks] == ["r", "g", "b"]
    mapped = [r for r in m.regions if r.mapped]
    assert [r.id for r in mapped] == m.region_ids
    assert len(mapped) == len(m.region_ids) > 0
    info = m.info()
    for r, j in zip(m.regions, info["regions"]):
        assert r.id == j["id"] and r.mapped == j["mapped"]
        assert r.rule == j["rule"] and r.neighbours == j["neighbours"]
        assert r.outline.dtype == np.float64 and r.outline.ndim == 2
        assert r.outline.shape == (len(j["outline"]), 2)
        assert np.allclose(r.outline, np.array(j["outline"]), atol=1e-6)
        assert len(r.holes) == len(j["holes"])
        for h, jh in zip(r.holes, j["holes"]):
            assert h.shape == (len(jh), 2) and np.allclose(h, np.array(jh), atol=1e-6)
        assert abs(r.area - j["area"]) < 1e-6
        # A predicate, or (observable rules) alternatives of one pair: "(A ∨ B)".
        pred = r"[A-Za-z]+\(\w+,\w+\)"
        assert all(re.match(rf"^({pred}|\({pred}( ∨ {pred})+\))$", p) for p in r.rule), r.rule


def test_relations_switch_observable_or_full(three_boxes):
    assert three_boxes.relations == "observable", "the default"
    assert len(pqs.Map.load(MAP, relations="full").region_ids) == 25
    room = pqs.Map.load(ROOT / "maps" / "room_6.toml")
    assert room.relations == "observable"
    assert all(r.mapped for r in room.regions), "observable maps absorb their slivers"
    obs = pqs.Map.load(MAP, relations="observable")
    assert obs.relations == "observable" and len(obs.region_ids) >= 15
    with pytest.raises(ValueError, match="observable or full"):
        pqs.Map.load(MAP, relations="partial")


def test_from_toml_equals_load(three_boxes):
    m = pqs.Map.from_toml(MAP.read_text())
    assert m.info() == three_boxes.info()
    assert m.source == MAP.read_text()


def test_observe_and_locate_match_the_cli(three_boxes):
    points = [(1.0, -2.0), (0.0, 0.0), (100.0, 0.0), (5.5, 3.0), (-2.5, 3.0)]
    at = [a for x, y in points for a in ("--at", f"{x},{y}")]
    observed = json.loads(run_cli("map", "observe", MAP, *at, "--json").stdout)
    located = json.loads(run_cli("map", "locate", MAP, *at, "--json").stdout)
    assert [three_boxes.observe(x, y) for x, y in points] == observed
    assert [three_boxes.locate(x, y) for x, y in points] == located
    assert three_boxes.locate_many(np.array(points)) == [l["region"] for l in located]


@settings(max_examples=200, deadline=None)
@given(st.lists(st.tuples(st.floats(-5, 9), st.floats(-5, 9)), min_size=1, max_size=30))
def test_locate_many_is_locate(points):
    m = pqs.Map.load(MAP) if not hasattr(test_locate_many_is_locate, "m") else test_locate_many_is_locate.m
    test_locate_many_is_locate.m = m
    many = m.locate_many(np.array(points, dtype=np.float64).reshape(-1, 2))
    assert many == [m.locate(x, y)["region"] for x, y in points]


def test_locate_many_shape_is_checked(three_boxes):
    with pytest.raises(ValueError, match=r"shape \(n, 2\)"):
        three_boxes.locate_many(np.zeros((3, 3)))


def test_render_svg(three_boxes, tmp_path):
    svg = three_boxes.render_svg()
    out = tmp_path / "map.svg"
    run_cli("map", "render", MAP, "-o", out)
    assert svg == out.read_text()
    with pytest.raises(ValueError):
        three_boxes.render_svg(scale=0)


# --- errors ---------------------------------------------------------------------------


def test_map_errors_are_the_clis(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text('name = "x"\n[[landmark]]\nid = 3\n')
    with pytest.raises(pqs.MapError) as e:
        pqs.Map.load(bad)
    assert isinstance(e.value, ValueError)
    assert str(e.value) == cli_error(run_cli("map", "info", bad, check=False))
    missing = tmp_path / "missing.toml"
    with pytest.raises(FileNotFoundError) as e:
        pqs.Map.load(missing)
    assert str(e.value) == cli_error(run_cli("map", "info", missing, check=False))
    with pytest.raises(pqs.MapError):
        pqs.Map.from_toml("not toml [")


def test_missing_log(tmp_path):
    missing = tmp_path / "missing.mcap"
    with pytest.raises(FileNotFoundError) as e:
        pqs.replay(missing)
    assert str(e.value) == cli_error(run_cli("replay", missing, check=False))


def test_damaged_log_is_a_log_error(short_log, tmp_path):
    data = short_log.read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: len(data) // 2])
    with pytest.raises(pqs.LogError) as e:
        pqs.replay(cut)
    assert isinstance(e.value, OSError)
    proc = run_cli("replay", cut, check=False)
    assert proc.returncode == 3
    assert str(e.value) == cli_error(proc)
    # The frames before the fault come with the error, as the CLI still tabulates them.
    partial = e.value.replay
    assert 0 < len(partial) < 600 and partial.report["frames"] == len(partial)


def test_model_errors(three_boxes, short_log, tmp_path):
    with pytest.raises(pqs.ModelError) as e:
        pqs.Filter(three_boxes, "learned")
    assert "the learned mode needs models" in str(e.value)
    with pytest.raises(pqs.ModelError) as e:
        pqs.replay(short_log, mode="learned")
    assert str(e.value) == cli_error(run_cli("replay", short_log, "--filter", "learned", check=False))
    junk = tmp_path / "junk.json"
    junk.write_text("{}")
    with pytest.raises(pqs.ModelError) as e:
        pqs.Filter(three_boxes, "learned", models=junk)
    assert str(e.value) == cli_error(
        run_cli("replay", short_log, "--filter", "learned", "--models", junk, check=False)
    )


def test_bad_arguments(three_boxes):
    with pytest.raises(ValueError, match="unknown mode"):
        pqs.Filter(three_boxes, "nope")
    with pytest.raises(TypeError, match="unexpected parameter"):
        pqs.Filter(three_boxes, sigmaa=1.0)
    with pytest.raises(ValueError, match="unknown evidence \"nope\": use argmax or soft"):
        pqs.Filter(three_boxes, evidence="nope")
    with pytest.raises(ValueError, match="unknown motion \"fly\": use nominal or odometry"):
        pqs.Filter(three_boxes, motion="fly")
    with pytest.raises(ValueError, match="unknown --filter"):
        pqs.replay(ROOT / "README.md", mode="nope")


# --- the filter -----------------------------------------------------------------------


def test_filter_steps():
    # Paper mode on the paper's map: the end-of-loop check below is a claim about its regions.
    three_boxes = pqs.Map.load(MAP, relations="full")
    f = pqs.Filter(three_boxes)
    n = len(three_boxes.region_ids)
    assert f.belief.shape == (n,) and np.allclose(f.belief, 1.0 / n)
    for x, y, yaw in trajectory(60):
        best = f.update(three_boxes.view(x, y, yaw))
        assert best == f.best() and best in f.region_ids
        f.predict()
        assert abs(f.belief.sum() - 1.0) < 1e-9
    # On the loop, paper mode ends near where the robot is.
    x, y, yaw = trajectory(60)[-1]
    f.update(three_boxes.view(x, y, yaw))
    truth = three_boxes.locate(x, y)["region"]
    if truth is not None:
        near = next(r for r in three_boxes.regions if r.id == f.best()).neighbours
        assert f.best() == truth or truth in near
    f.reset()
    assert np.allclose(f.belief, 1.0 / n) and f.pp is None


def test_detections_as_array(three_boxes):
    ids = [l["id"] for l in three_boxes.landmarks]
    a, b = pqs.Filter(three_boxes, "soft"), pqs.Filter(three_boxes, "soft")
    for x, y, yaw in trajectory(30):
        dets = three_boxes.view(x, y, yaw)
        rows = np.array(
            [[ids.index(d["landmark"]), *d["bbox"], *d["center"]] for d in dets], dtype=np.float64
        ).reshape(-1, 8)
        assert a.update(dets) == b.update(rows)
        a.predict(0.01)
        b.predict((0.01, 0.0))
        assert np.array_equal(a.belief, b.belief)


@pytest.mark.parametrize("mode", ["paper", "pqs", "soft", "odometry", "recovery", "metric", "best"])
def test_every_mode(three_boxes, mode):
    f = pqs.Filter(three_boxes, mode)
    for x, y, yaw in trajectory(20):
        f.update(three_boxes.view(x, y, yaw), camera={"fx": 589.3, "fy": 589.3, "cx": 320.0, "cy": 240.0, "width": 640, "height": 480})
        f.predict((0.05, 0.02))
    assert abs(f.belief.sum() - 1.0) < 1e-6


def test_a_map_pickles_to_the_same_regions():
    # Regression: a Map could not be pickled, so not sent to multiprocessing's workers.
    import pickle

    m = pqs.Map.load(MAP, resolution=0.07, relations="full")
    back = pickle.loads(pickle.dumps(m))
    assert (back.region_ids, back.relations, back.resolution) == (m.region_ids, "full", 0.07)
    assert [r.area for r in back.regions] == [r.area for r in m.regions]


def test_filter_parameters_out_of_range_are_refused(three_boxes):
    # Regression: recovery=2.0 was accepted and made beliefs negative.
    for params, name in [
        ({"recovery": 2.0}, "recovery"),
        ({"sigma": 0.0}, "sigma"),
        ({"second_ring": -0.1}, "second_ring"),
        ({"nominal_step": float("nan")}, "nominal_step"),
        ({"p_correct": 0.0}, "p_correct"),
        ({"confusion_decay": float("inf")}, "confusion_decay"),
    ]:
        with pytest.raises(ValueError, match=f"^Filter\\(\\): {name} must be"):
            pqs.Filter(three_boxes, "soft", **params)
    f = pqs.Filter(three_boxes, "recovery", recovery=1.0)
    f.update(three_boxes.view(*trajectory(1)[0]))
    assert np.all(f.belief >= 0.0)
    # Regression: the particle tracker took sigma and the rest and used none of them.
    with pytest.raises(ValueError, match="particle tracker: parameter .sigma. does not apply"):
        pqs.Filter(three_boxes, "metric", sigma=2.0)
    pqs.Filter(three_boxes, "metric", p_correct=0.9)


def test_a_misspelt_landmark_is_warned_about(three_boxes):
    # Regression: a detection of an id the map lacks was dropped without a word.
    f = pqs.Filter(three_boxes)
    dets = three_boxes.view(*trajectory(1)[0])
    assert dets
    dets[0] = {**dets[0], "landmark": "rd"}
    with pytest.warns(UserWarning, match='detection of "rd" skipped: no such landmark in the map \\(its landmarks: r, g, b\\)'):
        f.update(dets)
    # And a misspelt optional key, which dropped the depth.
    dets = three_boxes.view(*trajectory(1)[0])
    dets[0]["centre"] = dets[0].pop("center")
    with pytest.warns(UserWarning, match='detection key "centre" ignored: a detection has landmark, bbox, center, score'):
        f.update(dets)


def noisy(dets, rng):
    """Detections as a real detector gives them: jittered boxes and depths, some missed."""
    out = []
    for d in dets:
        if rng.random() < 0.15:
            continue
        u0, v0, u1, v1 = (float(v) for v in np.asarray(d["bbox"]) + rng.normal(0.0, 2.0, 4))
        c = None if rng.random() < 0.2 else [float(v) for v in np.asarray(d["center"]) * (1 + rng.normal(0, 0.01))]
        out.append({"landmark": d["landmark"], "bbox": [u0, v0, u1, v1], "center": c, "score": float(rng.random())})
    return out


def test_filter_equals_numpy():
    """The whole paper-mode step, detections to belief, equals the Python/NumPy reference
    (on the paper's full signature, which the reference implements)."""
    three_boxes = pqs.Map.load(MAP, relations="full")
    seer = pqs.Filter(three_boxes)
    ref = NumpyFilter(three_boxes, seer)
    rng = np.random.default_rng(7)
    for k, (x, y, yaw) in enumerate(trajectory(400)):
        dets = three_boxes.view(x, y, yaw)
        if k % 2:
            dets = noisy(dets, rng)
        assert np.array_equal(seer.perceive(dets), ref.perceiver.perceive(dets)), (x, y, yaw, dets)
    f, ref = pqs.Filter(three_boxes), NumpyFilter(three_boxes, pqs.Filter(three_boxes))
    for k, (x, y, yaw) in enumerate(trajectory(400)):
        dets = three_boxes.view(x, y, yaw)
        if k % 2:
            dets = noisy(dets, rng)
        f.update(dets)
        ref.update(dets)
        assert np.allclose(f.belief, ref.belief, rtol=0, atol=1e-9)
        f.predict()
        ref.predict()
        assert np.allclose(f.belief, ref.belief, rtol=0, atol=1e-9)


@settings(max_examples=40, deadline=None)
@given(
    st.lists(st.tuples(st.floats(-3.5, 7.5), st.floats(-3.5, 7.5), st.floats(-math.pi, math.pi)), min_size=1, max_size=25),
    st.integers(0, 2**32 - 1),
)
def test_filter_equals_numpy_anywhere(poses, seed):
    m = pqs.Map.load(MAP, relations="full")
    f = pqs.Filter(m)
    ref = NumpyFilter(m, f)
    rng = np.random.default_rng(seed)
    for x, y, yaw in poses:
        dets = noisy(m.view(x, y, yaw), rng)
        f.update(dets)
        ref.update(dets)
        f.predict()
        ref.predict()
        assert np.allclose(f.belief, ref.belief, rtol=0, atol=1e-9)


def test_particle_modes_export_nothing(three_boxes):
    with pytest.raises(ValueError, match="particle tracker"):
        pqs.Filter(three_boxes, "best").transition_matrix()


# --- replay and simulation --------------------------------------------------------------


def test_replay_matches_the_cli(short_log, tmp_path):
    r = pqs.replay(short_log)
    assert len(r) == 600 and r.modes == ["pqs", "best"]
    for a in (r.time, r.run, r.truth, r.pp, r.objects, *r.outputs.values()):
        assert a.shape == (600,)
    assert r.time.dtype == np.float64 and r.objects.dtype == np.uint8
    report, rows = tmp_path / "report.json", tmp_path / "frames.csv"
    run_cli("replay", short_log, "--report", report, "--csv", rows)
    assert_within(r.report, json.loads(report.read_text()))
    with open(rows) as fh:
        table = list(csv.DictReader(fh))
    ids = lambda a: [r.regions[i] if i >= 0 else "" for i in a]
    assert ids(r.truth) == [row["truth"] for row in table]
    assert ids(r.pp) == [row["pp"] for row in table]
    for mode in r.modes:
        assert ids(r.outputs[mode]) == [row[mode] for row in table]
    assert r.objects.tolist() == [int(row["objects"]) for row in table]
    assert r.truth_id == [row["truth_published"] for row in table]
    assert np.allclose(r.time, [float(row["time_s"]) for row in table], atol=1e-6)


def test_replay_with_a_map_and_all_modes(short_log, three_boxes):
    a = pqs.replay(short_log, map=three_boxes, mode="all")
    b = pqs.replay(short_log, map=str(MAP), mode="all")
    assert a.modes == ["pqs", "soft", "odometry", "recovery", "metric", "best"]
    for m in a.modes:
        assert np.array_equal(a.outputs[m], b.outputs[m])
    assert a.report["fault"] is None


def test_replay_on_a_map_of_other_landmarks_fails_as_the_cli(short_log):
    # Regression: Python returned an all-empty replay where the CLI exits 1.
    other = ROOT / "maps" / "warehouse_24.toml"
    with pytest.raises(pqs.LogError) as e:
        pqs.replay(short_log, map=str(other))
    proc = run_cli("replay", short_log, "--map", other, check=False)
    assert str(e.value) == cli_error(proc)


def test_simulate_writes_the_clis_bytes(three_boxes, tmp_path):
    py_log, cli_log = tmp_path / "py.mcap", tmp_path / "cli.mcap"
    summary = pqs.simulate(three_boxes, py_log, seed=5, duration=4.0, runs=2)
    run_cli("simulate", MAP, "-o", cli_log, "--seed", 5, "--duration", 4, "--runs", 2)
    assert py_log.read_bytes() == cli_log.read_bytes()
    pqs.simulate(str(MAP), tmp_path / "from_path.mcap", seed=5, duration=4.0, runs=2)
    assert (tmp_path / "from_path.mcap").read_bytes() == cli_log.read_bytes()
    assert summary["bytes"] == py_log.stat().st_size and sum(summary["objects"]) == summary["frames"]
    with pytest.raises(ValueError) as e:
        pqs.simulate(three_boxes, tmp_path / "x.mcap", duration=-1)
    assert str(e.value) == cli_error(run_cli("simulate", MAP, "-o", tmp_path / "x.mcap", "--duration=-1", check=False))


def test_simulate_refuses_runs_with_a_trajectory(three_boxes, tmp_path):
    # Regression: runs were accepted with a trajectory and ignored (the CLI refuses them).
    path = tmp_path / "t.csv"
    path.write_text("0,5.0,1.2,90\n1,5.0,1.5,90\n")
    for extra in ({"runs": 2}, {"duration": 10.0}):
        with pytest.raises(ValueError, match="cannot be given with trajectory"):
            pqs.simulate(three_boxes, tmp_path / "x.mcap", trajectory=path, **extra)
    assert not (tmp_path / "x.mcap").exists()


def test_replay_refuses_a_map_of_other_relations(short_log):
    # Regression: relations= was ignored when the map was a Map.
    full = pqs.Map.load(MAP, relations="full")
    with pytest.raises(ValueError, match='map was derived with relations="full", but relations="observable"'):
        pqs.replay(short_log, map=full, relations="observable")
    assert len(pqs.replay(short_log, map=full, relations="full", mode="paper")) > 0


def interrupted_after(seconds, work):
    """Runs `work` with Ctrl-C pressed after `seconds`: the seconds it ran, and whether it
    ended by KeyboardInterrupt."""
    import _thread
    import signal

    # Python ignores SIGINT when it started ignored (a background job of a script, as in CI):
    # the handler a terminal's Python has, for the length of the call.
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    timer = threading.Timer(seconds, _thread.interrupt_main)
    start = time.monotonic()
    timer.start()
    try:
        work()
        interrupted = False
    except KeyboardInterrupt:
        interrupted = True
    finally:
        timer.cancel()
        signal.signal(signal.SIGINT, previous)
    return time.monotonic() - start, interrupted


def test_ctrl_c_stops_a_simulation_and_a_replay(three_boxes, tmp_path):
    # Regression: both ran without the GIL and never looked at Python's signals, so Ctrl-C
    # waited for the whole run (minutes on a long log).
    log = tmp_path / "long.mcap"
    started = time.monotonic()
    pqs.simulate(three_boxes, log, duration=300.0)
    whole_simulation = time.monotonic() - started
    interrupted_log = tmp_path / "interrupted.mcap"
    took, interrupted = interrupted_after(
        0.05, lambda: pqs.simulate(three_boxes, interrupted_log, duration=300.0)
    )
    assert interrupted and took < 0.05 + whole_simulation / 2, (took, whole_simulation)
    assert not interrupted_log.exists()
    started = time.monotonic()
    pqs.replay(log, mode="paper")
    whole_replay = time.monotonic() - started
    took, interrupted = interrupted_after(0.02, lambda: pqs.replay(log, mode="paper"))
    assert interrupted and took < 0.02 + whole_replay / 2, (took, whole_replay)


@pytest.mark.filterwarnings("ignore:landmark .* seen whole")
def test_learn_map_is_the_clis(short_log, tmp_path):
    """`pqs.learn_map` writes what `pqs map learn` writes, and fails as it does."""
    learned = pqs.learn_map(short_log)
    out = tmp_path / "learned.toml"
    run_cli("map", "learn", short_log, "-o", out)
    assert learned.source == out.read_text()
    assert {l["id"] for l in learned.landmarks} == {"r", "g", "b"}
    assert learned.relations == "observable" and learned.regions
    boxes_only = pqs.learn_map(short_log, polygons=False)
    run_cli("map", "learn", short_log, "-o", out, "--boxes-only")
    assert boxes_only.source == out.read_text()
    # The CLI's `warning:` lines are Python warnings, word for word.
    fewest = min(
        json.loads(run_cli("map", "learn", short_log, "-o", out, "--json").stdout)["landmarks"],
        key=lambda l: l["keyframes"],
    )
    threshold = fewest["keyframes"] + 1
    proc = run_cli("map", "learn", short_log, "-o", out, "--min-keyframes", threshold)
    expected = [l[len("warning: ") :] for l in proc.stderr.splitlines() if l.startswith("warning: ")]
    assert any(f'landmark "{fewest["id"]}" left out' in w for w in expected), proc.stderr
    with pytest.warns(UserWarning) as caught:
        pqs.learn_map(short_log, min_keyframes=threshold)
    assert [str(w.message) for w in caught] == expected
    with pytest.raises(FileNotFoundError):
        pqs.learn_map(tmp_path / "missing.mcap")
    with pytest.raises(OSError) as e:
        pqs.learn_map(short_log, min_keyframes=100000)
    proc = run_cli("map", "learn", short_log, "-o", out, "--min-keyframes", 100000, check=False)
    assert str(e.value) == cli_error(proc)
    # Regression: NaN reached the solver and panicked (PanicException); 0 was accepted.
    for bad in (float("nan"), float("inf"), 0.0):
        with pytest.raises(ValueError, match="mount_height must be a positive number"):
            pqs.learn_map(short_log, mount_height=bad)
    with pytest.raises(ValueError, match="camera_yaw_deg must be finite"):
        pqs.learn_map(short_log, camera_yaw_deg=float("nan"))


def test_gil_is_released(three_boxes, short_log, tmp_path):
    """Python threads run while Rust simulates and replays."""

    def busy(work):
        done = threading.Event()
        ticks = 0
        t = threading.Thread(target=lambda: (work(), done.set()))
        t.start()
        while not done.is_set():
            ticks += 1
            time.sleep(0.001)
        t.join()
        return ticks

    assert busy(lambda: pqs.simulate(three_boxes, tmp_path / "long.mcap", duration=60.0)) > 20
    assert busy(lambda: pqs.replay(tmp_path / "long.mcap")) > 20
    assert busy(lambda: pqs.Map.load(MAP, resolution=0.02)) > 5


# --- the package as shipped -------------------------------------------------------------


def test_package_layout():
    import importlib.resources as res
    import pqs._pqs as ext

    assert pqs.Map is ext.Map and pqs.__version__ == ext.__version__
    files = res.files("pqs")
    assert (files / "py.typed").is_file() and (files / "_pqs.pyi").is_file()
    assert pqs.Map.load.__doc__ and pqs.Filter.update.__doc__ and pqs.replay.__doc__
    assert issubclass(pqs.MapError, ValueError) and issubclass(pqs.LogError, OSError)
    assert issubclass(pqs.ModelError, ValueError)


def test_readme_example(tmp_path):
    """The README's Python example runs as written (from the repository root) and prints what
    the README says it prints."""
    text = (ROOT / "README.md").read_text()
    blocks = re.findall(r"```python\n(.*?)```\n\nprints\n\n```text\n(.*?)```", text, re.S)
    assert blocks, "no python example with its output in README.md"
    code, printed = blocks[0]
    proc = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout == printed
