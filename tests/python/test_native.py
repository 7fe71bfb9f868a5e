"""The in-process package (`import hawkmoth`, PyO3): the CLI's numbers to the bit, typed errors, the
interpreter lock released; and its Dask studies on a real distributed cluster on loopback (a scheduler and
two worker processes), equal to the same study run serially, surviving a killed worker."""
import json
import math
import os
import signal
import socket
import subprocess
import sys
import threading
import time

import numpy as np
import pytest

import hawkmoth
from conftest import HAWKMOTH

# A short scenario keeps the distributed tests to tens of seconds.
SCENARIO = {"model": "m2", "w_ref": 0.3, "duration": 2.0}


def cli(*args):
    return json.loads(subprocess.run([HAWKMOTH, *args], check=True, capture_output=True, text=True, timeout=300).stdout)


@pytest.mark.parametrize("model", ["m1", "m2"])
def test_trim_and_linearisation_equal_the_cli_to_the_bit(model):
    t, c = hawkmoth.trim(model=model), cli("trim", "--model", model, "--json")
    assert [math.degrees(v) for v in t["controls"]] == [c["controls"][k] for k in ("phi_0_deg", "alpha_m_deg", "alpha_0_deg")]
    assert t["residual"] == c["residual"] and t["iterations"] == c["iterations"]
    p, c = hawkmoth.trim(model=model, kind="periodic"), cli("trim", "--model", model, "--periodic", "--json")
    assert math.degrees(p["controls"][1]) == c["controls"]["alpha_m_deg"]
    assert list(p["orbit_start"]) == [c["orbit_start"][n] for n in ("u", "w", "theta", "q")]
    assert [complex(e["re"], e["im"]) for e in c["floquet_exponents"]] == list(p["floquet_exponents"])
    lin, c = hawkmoth.linearize(model=model), cli("linearize", "--model", model, "--json")
    assert np.array_equal(lin["A"], np.array(c["A"])) and np.array_equal(lin["B"], np.array(c["B"]))
    assert list(lin["state_names"]) == c["states"] and list(lin["input_names"]) == c["inputs"]


def test_a_scenario_equals_the_cli_to_the_bit():
    r = hawkmoth.scenario(w_ref=0.3, model="m2", fidelity="periodic", samples=True)
    c = cli("scenario", "--model", "m2", "--fidelity", "periodic", "--command", "w=0.3", "--json")
    s = c["runs"][0]
    assert r["summary"]["followed"] is True and s["followed"] is True
    assert r["summary"]["final_mean_deviation"] == s["final_mean_deviation"]
    assert set(s["final_mean_deviation"]) == {"d_u", "d_w", "d_theta", "d_q"}
    assert len(r["time"]) == len(r["d_u"]) == len(r["d_alpha_m"]) > 100


def test_a_batch_flies_each_vehicle_as_simulate_flies_it_alone_to_rounding():
    # Three Model 2 vehicles with lighter and heavier wings, each from its own exact hover.
    params = [{"wing_mass": m} for m in (3.0e-5, 4.0e-5, 4.7e-5)]
    hovers = [hawkmoth.trim(model="m2", kind="periodic", params=p) for p in params]
    args = (params, [h["controls"] for h in hovers], [h["orbit_start"] for h in hovers])
    runs = hawkmoth.simulate_batch(*args, model="m2", duration=0.5, decimate=10)
    serial = hawkmoth.simulate_batch(*args, model="m2", duration=0.5, decimate=10, threads=1)
    for p, run, one in zip(params, runs, serial):
        for k in ("time", "u", "w", "theta", "q"):
            np.testing.assert_array_equal(run[k], one[k])
        # Alone, to rounding: the lanes fuse multiplies and adds, a vehicle alone does not (1e-12 bounds the
        # rounding grown over the run; a fault in the lanes' field would be of the order of the state).
        alone = hawkmoth.simulate(model="m2", start="periodic", duration=0.5, decimate=10, params=p)
        np.testing.assert_array_equal(run["time"], alone["time"])
        for k in ("u", "w", "theta", "q"):
            np.testing.assert_allclose(run[k], alone[k], rtol=1e-12, atol=1e-12)
        # In a batch of its own, to the bit: a lane does not see its neighbours.
        i = params.index(p)
        own = hawkmoth.simulate_batch([p], [args[1][i]], [args[2][i]], model="m2", duration=0.5, decimate=10)[0]
        for k in ("time", "u", "w", "theta", "q"):
            np.testing.assert_array_equal(run[k], own[k])
        assert run["diverged"] is None
        np.testing.assert_array_equal(run["time"], runs[0]["time"])  # the samples line up
    with pytest.raises(ValueError, match="frequency_hz"):
        hawkmoth.simulate_batch([{}, {"frequency_hz": 31.0}], [hovers[0]["controls"]] * 2, [hovers[0]["orbit_start"]] * 2)
    with pytest.raises(ValueError, match="one start per vehicle"):
        hawkmoth.simulate_batch([{}], [], [])


def test_the_lq_design_and_floquet_and_python_control():
    d = hawkmoth.design_lqr(model="m1")
    assert d["K"].shape == (3, 7) and np.all(d["closed_loop_poles"].real < 0)
    f = hawkmoth.floquet(model="m2")
    assert np.max(np.abs(f["multipliers"])) > 1.0  # open-loop hover is unstable
    pytest.importorskip("control")
    sys_ = hawkmoth.to_control(hawkmoth.linearize(model="m1"))
    assert sys_.ninputs == 3 and sys_.noutputs == 3 and sys_.nstates == 4
    assert sorted(np.round(sys_.poles(), 9), key=lambda z: (z.real, z.imag)) == sorted(
        np.round(hawkmoth.linearize(model="m1")["poles"], 9), key=lambda z: (z.real, z.imag))


@pytest.mark.parametrize("call,needle", [
    (lambda: hawkmoth.trim(params={"body_mass": -1.0}), "body_mass"),
    (lambda: hawkmoth.trim(params={"no_such_parameter": 1.0}), "no_such_parameter"),
    (lambda: hawkmoth.trim(params={"body_mass": "heavy"}), "body_mass"),
    (lambda: hawkmoth.trim(model="m9"), "m9"),
    (lambda: hawkmoth.scenario(u_ref=float("nan")), "u_ref"),
    (lambda: hawkmoth.scenario(feedback="psychic"), "psychic"),
    (lambda: hawkmoth.simulate(duration=-1.0), "duration"),
])
def test_bad_input_raises_value_error_naming_the_field(call, needle):
    with pytest.raises(ValueError, match=needle):
        call()


def test_a_vehicle_without_a_hover_orbit_raises_runtime_error():
    with pytest.raises(RuntimeError, match="no periodic orbit"):
        hawkmoth.trim(model="m2", kind="periodic", params={"wing_mass": 6e-5})


def test_the_interpreter_lock_is_released_while_the_model_computes():
    done = threading.Event()
    worker = threading.Thread(target=lambda: (hawkmoth.scenario(w_ref=0.3, model="m2", duration=10.0, samples=False), done.set()))
    worker.start()
    count = 0
    while not done.is_set():
        count += 1
    worker.join()
    # Holding the lock for the whole run would leave this thread a handful of iterations at most.
    assert count > 10_000, count


# --- Dask ------------------------------------------------------------------------------------------------


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class Cluster:
    """`dask scheduler` and two `dask worker` processes on loopback."""

    def __init__(self):
        exe = os.path.join(os.path.dirname(sys.executable), "dask")
        self.port = free_port()
        self.address = f"tcp://127.0.0.1:{self.port}"
        self.scheduler = subprocess.Popen([exe, "scheduler", "--host", "127.0.0.1", "--port", str(self.port), "--no-dashboard"],
                                          stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        self.workers = [subprocess.Popen([exe, "worker", self.address, "--no-nanny", "--nthreads", "1", "--no-dashboard",
                                          "--host", "127.0.0.1"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
                        for _ in range(2)]
        from dask.distributed import Client

        self.client = Client(self.address, timeout=60)
        self.client.wait_for_workers(2, timeout=60)

    def stop(self):
        self.client.close()
        for p in self.workers + [self.scheduler]:
            p.terminate()
        for p in self.workers + [self.scheduler]:
            try:
                p.wait(timeout=20)
            except subprocess.TimeoutExpired:
                p.kill()


@pytest.fixture
def cluster():
    pytest.importorskip("dask.distributed")
    c = Cluster()
    yield c
    c.stop()


def spread():
    from hawkmoth.studies import Normal, Uniform

    nominal = {p["name"]: p["default"] for p in hawkmoth.parameters()}
    return {"wing_mass": Normal(nominal["wing_mass"], 0.05, relative=True), "air_density": Uniform(1.15, 1.25),
            "body_inertia_y": Normal(nominal["body_inertia_y"], 0.1, relative=True)}


def serial_rows(n, seed):
    """The same study without Dask: the same draws, run one after the other in this process."""
    import pandas as pd
    from hawkmoth.studies import run_rows

    rng = np.random.default_rng(seed)
    draws = {k: d.sample(rng, n) for k, d in spread().items()}
    rows = [{"run": i, **{k: float(v[i]) for k, v in draws.items()}} for i in range(n)]
    return pd.DataFrame.from_records(run_rows(rows, SCENARIO)).sort_values("run", ignore_index=True)


def same_rows(a, b):
    cols = [c for c in a.columns if c != "seconds"]
    assert list(a.columns) == list(b.columns)
    pd = pytest.importorskip("pandas")
    pd.testing.assert_frame_equal(a[cols], b[cols], check_exact=True)


def test_a_monte_carlo_on_a_distributed_cluster_gives_exactly_the_serial_rows(cluster):
    from hawkmoth.studies import monte_carlo, success_rate

    df = monte_carlo(spread(), n=200, seed=7, scenario=SCENARIO, client=cluster.client, chunk_size=10, progress=False)
    assert len(df) == 200 and list(df["run"]) == list(range(200))
    same_rows(df, serial_rows(200, 7))
    r = success_rate(df)
    assert r["followed"] > 100, df["verdict"].value_counts()  # a study of real flights, not of errors
    print(f"200 runs on 2 workers: {r['followed']} followed, rate {r['rate']:.3f} [{r['low']:.3f}, {r['high']:.3f}];"
          f" verdicts {df['verdict'].value_counts().to_dict()}")


def test_the_turbulence_monte_carlo_on_the_cluster(cluster):
    import pandas as pd
    from hawkmoth.studies import HOVER_BOUNDS, hold_probability, turbulence, turbulence_rows

    df = turbulence([0.0, 0.05, 0.2], n=6, seed=3, client=cluster.client, chunk_size=4, progress=False)
    assert len(df) == 36 and list(df["run"]) == list(range(36))
    assert (df["verdict"] != "error").all(), df["error"].dropna().unique()
    # The rows depend on the seed alone: the same rows run here, one after the other.
    rows = df[["run", "feedback", "intensity", "turbulence_seed"]].to_dict("records")
    base = {"model": "m2", "scale": 1.0, "speed": 0.3, "duration": 5.0, "steps_per_beat": 100,
            "bounds": HOVER_BOUNDS, "params": {}}
    same_rows(df, pd.DataFrame.from_records(turbulence_rows(rows, base)))
    p = hold_probability(df).set_index(["feedback", "intensity"])["probability"]
    print("probability of holding hover (once-per-beat deviations within 0.05 m/s, 5 deg) against Dryden "
          f"intensity:\n{hold_probability(df).to_string(index=False)}")
    # The beat-map servo holds calm air always and strong turbulence never, and no better as it strengthens;
    # the thesis's continuous servo does not hold Model 2's hover even in calm air (docs/validity.md section 3).
    beat_map = [p[("beat-map", x)] for x in (0.0, 0.05, 0.2)]
    assert beat_map[0] == 1.0 and beat_map[2] == 0.0 and beat_map == sorted(beat_map, reverse=True)
    assert all(p[("continuous", x)] == 0.0 for x in (0.0, 0.05, 0.2))
    with pytest.raises(ValueError):
        turbulence([-0.1], n=2, seed=1, client=cluster.client)


def test_killing_a_worker_mid_study_still_gives_every_row(cluster):
    from hawkmoth.studies import monte_carlo

    result = {}
    t = threading.Thread(target=lambda: result.setdefault("df", monte_carlo(
        spread(), n=60, seed=11, scenario=SCENARIO, client=cluster.client, chunk_size=3, progress=False)))
    t.start()
    # Let some tasks finish, then kill one worker (no goodbye: SIGKILL) while others are in flight.
    deadline = time.time() + 60
    while time.time() < deadline and not any(
            s == "memory" for s in cluster.client.run_on_scheduler(lambda dask_scheduler: [
                ts.state for ts in dask_scheduler.tasks.values()])):
        time.sleep(0.2)
    os.kill(cluster.workers[0].pid, signal.SIGKILL)
    t.join(timeout=300)
    assert not t.is_alive(), "the study did not finish after a worker was killed"
    df = result["df"]
    assert len(df) == 60 and list(df["run"]) == list(range(60))
    same_rows(df, serial_rows(60, 11))


def test_a_sweep_on_the_cluster_gives_the_grid_in_order(cluster):
    import pandas as pd
    from hawkmoth.studies import run_rows, sweep

    grid = {"wing_mass": [4.0e-5, 4.7e-5], "air_density": [1.2, 1.25]}
    df = sweep(grid, scenario=SCENARIO, client=cluster.client, chunk_size=3, progress=False)
    assert [(r.wing_mass, r.air_density) for r in df.itertuples()] == [(4.0e-5, 1.2), (4.0e-5, 1.25), (4.7e-5, 1.2), (4.7e-5, 1.25)]
    rows = [{"run": i, "wing_mass": m, "air_density": d} for i, (m, d) in enumerate([(4.0e-5, 1.2), (4.0e-5, 1.25), (4.7e-5, 1.2), (4.7e-5, 1.25)])]
    same_rows(df, pd.DataFrame.from_records(run_rows(rows, SCENARIO)))
    assert set(df["verdict"]) <= {"followed", "not followed", "diverged", "no hover"}


# --- hostile input: Ctrl-C, memory, misspelt study parameters --------------------------------------------

LONG_CALLS = {
    # Each runs for tens of seconds uninterrupted.
    "simulate": "hawkmoth.simulate(model='m2', duration=16000.0, decimate=100000)",
    "scenario": "hawkmoth.scenario(model='m2', w_ref=0.3, duration=3000.0, decimate=100000, samples=False)",
    "periodic trim": "hawkmoth.trim(model='m2', kind='periodic', steps_per_beat=100000)",
}


@pytest.mark.parametrize("call", list(LONG_CALLS))
def test_ctrl_c_stops_a_long_native_call_within_a_second(call):
    code = ("import sys, time, hawkmoth\n"
            "print('started', flush=True)\n"
            "t0 = time.monotonic()\n"
            "try:\n"
            f"    {LONG_CALLS[call]}\n"
            "    print('finished', flush=True)\n"
            "except KeyboardInterrupt:\n"
            "    print('interrupted', flush=True)\n")
    p = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        assert p.stdout.readline().strip() == "started"
        time.sleep(1.5)
        t0 = time.monotonic()
        p.send_signal(signal.SIGINT)
        out, err = p.communicate(timeout=10)
        stopped = time.monotonic() - t0
    finally:
        if p.poll() is None:
            p.kill()
    assert out.strip() == "interrupted", (out, err)
    assert stopped < 1.5, f"{call} took {stopped:.2f} s to stop after SIGINT"


def test_a_run_too_large_for_the_memory_raises_memoryerror_instead_of_aborting():
    code = ("import resource, hawkmoth\n"
            "resource.setrlimit(resource.RLIMIT_AS, (3 << 29, 3 << 29))  # 1.5 GiB of address space\n"
            "for name, call in [\n"
            "    ('simulate', lambda: hawkmoth.simulate(model='m1', duration=16000.0)),\n"
            "    ('batch', lambda: hawkmoth.simulate_batch([{}] * 8, [[0.0, 0.46, 0.0]] * 8, [[0.0, 0.0, 1.55, 0.0]] * 8, duration=2000.0)),\n"
            "]:\n"
            "    try:\n"
            "        call()\n"
            "        print(name, 'ran')\n"
            "    except MemoryError as e:\n"
            "        print(name, 'MemoryError', e)\n"
            "print(hawkmoth.trim()['residual'] < 1e-9)\n")
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, (p.returncode, p.stderr[-2000:])
    lines = p.stdout.splitlines()
    assert lines[0].startswith("simulate MemoryError") and "MiB" in lines[0], p.stdout
    assert lines[1].startswith("batch MemoryError"), p.stdout
    assert lines[2] == "True", p.stdout  # the interpreter carries on


def test_studies_refuse_a_misspelt_parameter_and_count_invalid_draws_apart():
    pd = pytest.importorskip("pandas")
    from hawkmoth.studies import Normal, monte_carlo, run_rows, success_rate, sweep

    t0 = time.monotonic()
    with pytest.raises(ValueError, match="unknown parameter `wing_mas`.*wing_mass"):
        sweep({"wing_mas": [4.7e-5]}, scenario=SCENARIO, progress=False)
    with pytest.raises(ValueError, match="unknown parameter `body_mas`"):
        monte_carlo({"body_mas": Normal(1.0, 0.1)}, n=4, seed=1, scenario=SCENARIO, progress=False)
    with pytest.raises(ValueError, match="unknown parameter `no_such`"):
        sweep({"wing_mass": [4.7e-5]}, scenario={**SCENARIO, "params": {"no_such": 1.0}}, progress=False)
    assert time.monotonic() - t0 < 5, "a misspelt name must be refused before any cluster starts"
    rows = run_rows([{"run": 0, "body_mass": -1.0}, {"run": 1, "wing_mass": 4.7e-5}], SCENARIO)
    assert [r["verdict"] for r in rows] == ["invalid", "followed"], rows
    r = success_rate(pd.DataFrame.from_records(rows))
    assert (r["runs"], r["followed"], r["invalid"], r["rate"]) == (1, 1, 1, 1.0), r
    empty = success_rate(pd.DataFrame(columns=["run", "verdict"]))
    assert empty["runs"] == 0 and math.isnan(empty["rate"]) and (empty["low"], empty["high"]) == (0.0, 1.0)
