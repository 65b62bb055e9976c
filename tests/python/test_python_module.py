"""The tern Python module against the C++ tool and runtime (issue #21's "Done when").

Run by ctest (tests/python/CMakeLists.txt) against a staged install: PYTHONPATH points
into it, TERN_EXE is the installed `tern`, TERN_LOOKUP_REF the runtime's generic lookup
(lookup_ref.cpp), TERN_TEST_WORK a scratch folder.
"""
import csv
import json
import os
import shutil
import signal
import subprocess
import threading
import time
import unittest

import numpy as np

import tern

TERN = os.environ["TERN_EXE"]
WORK = os.environ["TERN_TEST_WORK"]
STAGE = os.environ["TERN_STAGE"]

_solved = {}


def fresh_dir(name):
    d = os.path.join(WORK, name)
    shutil.rmtree(d, ignore_errors=True)
    os.makedirs(d)
    return d


def specs():
    # A 2-D grid (pendulum) and a 4-D one (the acrobot, coarse enough for seconds).
    return {"pendulum": tern.Spec.preset("pendulum"),
            "acrobot": tern.Spec.preset("acrobot-small").coarsen(3)}


def solved(key):
    if key not in _solved:
        _solved[key] = tern.solve(specs()[key])
    return _solved[key]


def bits(a):
    a = np.ascontiguousarray(a)
    return a.view(np.uint8 if a.dtype.itemsize == 1 else np.uint32)


class RoundTrip(unittest.TestCase):
    """spec -> solve -> artifact -> numpy -> lookups, bit for bit with the C++ side."""

    def test_module_comes_from_the_staged_install(self):
        self.assertTrue(os.path.realpath(tern.__file__).startswith(os.path.realpath(STAGE)), tern.__file__)

    def test_spec_toml_round_trip(self):
        for name in tern.Spec.presets():
            s = tern.Spec.preset(name)
            t = s.to_toml()
            s2 = tern.Spec.from_toml(t)
            self.assertEqual(s2.to_toml(), t, name)
            self.assertEqual(s2.hash, s.hash)
        s = tern.Spec.preset("pendulum")
        s.torque = 3.5
        s.plant_params = {"m": 1.25}
        axes = s.axes
        axes[1].step = 20.0
        axes[1].min, axes[1].max = -350.0, 350.0
        s.axes = axes
        s2 = tern.Spec.from_toml(s.to_toml())
        self.assertEqual((s2.torque, s2.plant_params["m"], s2.axes[1].step, s2.shape), (3.5, 1.25, 20.0, (18, 36)))
        with self.assertRaises(KeyError):
            s.plant_params = {"no_such": 1.0}
        self.assertEqual(s.sweep_order, "jacobi")
        s.sweep_order = "slabs"
        self.assertIn('sweep_order = "slabs"', s.to_toml())
        self.assertEqual(tern.Spec.from_toml(s.to_toml()).sweep_order, "slabs")
        with self.assertRaises(ValueError):
            s.sweep_order = "slab"
        # The care region: none by default; set, it round-trips and takes part in the hash.
        self.assertEqual((s.care_trials, s.care_rates, s.care_shell_holds), (0, [], None))
        before = s.hash
        s.care_trials, s.care_rates, s.care_dilation, s.care_shell_holds = 64, [5.0, 50.0], 2, 1.5
        s2 = tern.Spec.from_toml(s.to_toml())
        self.assertEqual((s2.care_trials, s2.care_rates, s2.care_dilation, s2.care_shell_holds), (64, [5.0, 50.0], 2, 1.5))
        self.assertNotEqual(s2.hash, before)
        s.care_rates = []
        with self.assertRaises(ValueError):
            s.validate()
        # The CLI's canonical text of the preset.
        cli = subprocess.run([TERN, "spec", "show", "acrobot"], check=True, capture_output=True, text=True).stdout
        self.assertEqual(tern.Spec.preset("acrobot").to_toml(), cli)

    def test_artifact_save_load_and_arrays(self):
        d = fresh_dir("roundtrip")
        for key, spec in specs().items():
            a = solved(key)
            self.assertTrue(a.converged)
            self.assertEqual(a.values.shape, spec.shape)
            self.assertEqual((a.values.dtype, a.policy.dtype, a.admissible.dtype), (np.float32, np.int8, np.uint8))
            self.assertFalse(a.values.flags.writeable)
            self.assertEqual(a.log.dtype.names, ("sweep", "max_delta", "changed"))
            self.assertEqual(len(a.log), a.sweeps)
            self.assertTrue(set(np.unique(a.policy)) <= {-1, 0, 1})
            path = os.path.join(d, key + ".tern")
            a.save(path)
            b = tern.load(path)
            for f in ("values", "policy", "admissible"):
                self.assertTrue(np.array_equal(bits(getattr(a, f)), bits(getattr(b, f))), f)
            self.assertTrue(np.array_equal(a.log, b.log))
            self.assertEqual(b.spec.to_toml(), spec.to_toml())
            # The same artifact bytes as `tern solve` writes for the same spec.
            toml = os.path.join(d, key + ".toml")
            with open(toml, "w") as f:
                f.write(spec.to_toml())
            cli = os.path.join(d, key + "_cli.tern")
            subprocess.run([TERN, "solve", "--spec", toml, "-o", cli, "-q"], check=True, capture_output=True)
            with open(cli, "rb") as f1, open(path, "rb") as f2:
                self.assertEqual(f1.read(), f2.read(), key)
            # grid: the node coordinates, as nodes() lays them out (last axis fastest).
            mesh = np.meshgrid(*a.grid, indexing="ij")
            self.assertTrue(np.array_equal(np.stack([m.ravel() for m in mesh], axis=1), a.nodes()))

    def lookups_against_cpp(self, key, states, fmt, mode):
        a = solved(key)
        d = fresh_dir("lookups")
        art = os.path.join(d, key + ".tern")
        a.save(art)
        sfile, ofile = os.path.join(d, "states.f32"), os.path.join(d, "out.bin")
        np.ascontiguousarray(states, dtype=np.float32).tofile(sfile)
        subprocess.run([os.environ["TERN_LOOKUP_REF"], art, fmt, mode, sfile, ofile], check=True)
        raw = np.fromfile(ofile, dtype=np.uint8)
        n = len(states)
        ref_sign = raw[:n].view(np.int8)
        ref_torque = raw[n:5 * n].view(np.float32)
        ref_status = raw[5 * n:6 * n]
        pol = tern.Policy(a, format=fmt, lookup=mode)
        sign, torque, status = pol.lookup(states)
        self.assertTrue(np.array_equal(sign, ref_sign), (key, fmt, mode))
        self.assertTrue(np.array_equal(bits(torque), bits(ref_torque)), (key, fmt, mode))
        self.assertTrue(np.array_equal(status, ref_status), (key, fmt, mode))
        self.assertTrue(np.array_equal(bits(pol(states)), bits(ref_torque)))
        self.assertTrue(np.array_equal(pol.signs(states), ref_sign))
        for i in range(0, n, max(1, n // 200)):  # one at a time, as a Python loop calls it
            self.assertEqual(pol.action(states[i].tolist()), (int(ref_sign[i]), float(ref_torque[i]), int(ref_status[i])))
        return pol, sign, status

    def test_lookups_bit_identical_to_runtime_on_every_node_of_both_halves(self):
        rng = np.random.default_rng(21)
        for key in ("pendulum", "acrobot"):
            a = solved(key)
            stored, mirrored = a.nodes("stored"), a.nodes("mirrored")
            dims = stored.shape[1]
            # Between nodes, outside the velocity range, many turns, and NaN/Inf/huge inputs.
            lo = np.min(stored, axis=0) - 1.0
            hi = np.max(stored, axis=0) + 1.0
            rand = rng.uniform(lo, hi, size=(20000, dims)).astype(np.float32)
            bounded = np.array([ax.kind == "bounded" for ax in a.spec.axes])
            edge = np.array([[np.nan] + [0.0] * (dims - 1), [np.inf] + [0.0] * (dims - 1),
                             np.where(bounded, 1e38, 0.5), [1e6] + [0.0] * (dims - 1),
                             np.where(bounded, 0.0, -40.0 * np.pi + 0.1)], dtype=np.float32)
            states = np.concatenate([stored, mirrored, rand, edge])
            for fmt in ("packed2", "base3", "blocks", "blocks-flat", "runs"):
                for mode in ("nearest", "vote"):
                    pol, sign, status = self.lookups_against_cpp(key, states, fmt, mode)
                    if fmt in ("packed2", "base3") and mode == "nearest":
                        # Lossless formats: each node's own action, its reflection's negated.
                        n = len(stored)
                        self.assertTrue(np.array_equal(sign[:n], a.policy.ravel()), key)
                        self.assertTrue(np.array_equal(sign[n:2 * n], -a.policy.ravel()), key)
                        self.assertTrue((status[:2 * n] == 0).all())
            self.assertEqual([tern.STATUS[int(c)] for c in status[-5:-1]], ["invalid", "invalid", "clamped", "invalid"])

    def test_compile_equals_tern_compile(self):
        d = fresh_dir("compile")
        a = solved("acrobot")
        art = os.path.join(d, "a.tern")
        a.save(art)
        for fmt in ("packed2", "blocks", "runs"):
            hpp = os.path.join(d, fmt + ".hpp")
            subprocess.run([TERN, "compile", art, "-o", hpp, "--name", "acro", "--format", fmt], check=True,
                           capture_output=True)
            with open(hpp) as f:
                self.assertEqual(tern.compile(a, format=fmt, name="acro"), f.read(), fmt)
        # The header's table, wrapped again by Policy.from_table, looks up as the artifact's policy.
        pol = tern.Policy(a, format="blocks")
        again = tern.Policy.from_table(a.spec, pol.table, "blocks")
        x = a.nodes()
        self.assertTrue(np.array_equal(pol.signs(x), again.signs(x)))
        with self.assertRaises(ValueError):
            tern.Policy.from_table(a.spec, pol.table[:10], "blocks")
        runs = tern.Policy(a, format="runs")
        self.assertTrue(np.array_equal(runs.signs(x), tern.Policy.from_table(a.spec, runs.table, "runs").signs(x)))
        with self.assertRaises(ValueError):
            tern.Policy.from_table(a.spec, runs.table[:-1], "runs")


class BadInput(unittest.TestCase):
    """Bad specs raise SpecError with the CLI's file:line:key message; bad files raise too."""

    def test_bad_spec_text_and_file(self):
        d = fresh_dir("badspec")
        text = tern.Spec.preset("pendulum").to_toml()
        lines = text.splitlines(keepends=True)
        # The second axis's step, made negative.
        idx = [i for i, l in enumerate(lines) if l.startswith("step")][1]
        lines[idx] = "step = -10.0\n"
        bad = "".join(lines)
        with self.assertRaises(tern.SpecError) as cm:
            tern.Spec.from_toml(bad, origin="mine.toml")
        self.assertIsInstance(cm.exception, ValueError)
        msg = str(cm.exception)
        self.assertTrue(msg.startswith("mine.toml:%d:" % (idx + 1)), msg)
        self.assertIn("axis[1].step", msg)
        path = os.path.join(d, "bad.toml")
        with open(path, "w") as f:
            f.write(bad)
        with self.assertRaises(tern.SpecError) as cm:
            tern.Spec.from_toml(path)
        msg = str(cm.exception)
        cli = subprocess.run([TERN, "solve", "--spec", path, "-o", os.path.join(d, "x.tern")], capture_output=True,
                             text=True)
        self.assertEqual(cli.returncode, 3)
        self.assertIn(msg, cli.stderr)
        self.assertTrue(msg.startswith(path + ":"), msg)
        with self.assertRaises(tern.SpecError):
            tern.Spec.preset("no-such-preset")
        with self.assertRaises(tern.SpecError):
            tern.Spec.from_toml("name = 3\n")

    def test_bad_artifact_and_missing_file(self):
        d = fresh_dir("badart")
        with self.assertRaises(OSError):
            tern.load(os.path.join(d, "missing.tern"))
        a = tern.solve(tern.Spec.preset("pendulum"))
        path = os.path.join(d, "p.tern")
        a.save(path)
        data = bytearray(open(path, "rb").read())
        data[len(data) // 2] ^= 0xFF
        with open(path, "wb") as f:
            f.write(data)
        with self.assertRaises(tern.ArtifactError):
            tern.load(path)
        with self.assertRaises(TypeError):
            tern.sim(a, no_such_option=1)
        with self.assertRaises(ValueError):
            tern.sim(a, lookup="sideways")


# Wall-clock fields of `tern sim --json`: they differ from run to run.
TIMING = {"step_time_max_us", "step_time_mean_us", "missed_deadlines", "missed_releases", "overruns"}


def deterministic(j):
    out = {k: v for k, v in j.items() if k not in TIMING and k not in ("per_trial", "table")}
    if "runs" in out:
        out["runs"] = [deterministic(r) for r in out["runs"]]
    return out


class SimEqualsCli(unittest.TestCase):
    """tern.sim equals `tern sim --json/--csv` on the same seed and options."""

    def check(self, key, cli_args, kwargs):
        d = fresh_dir("sim")
        art = os.path.join(d, key + ".tern")
        solved(key).save(art)
        jpath, cpath = os.path.join(d, "m.json"), os.path.join(d, "t.csv")
        subprocess.run([TERN, "sim", art, "--json", jpath, "--csv", cpath, "-q"] + cli_args, check=True,
                       capture_output=True)
        with open(jpath) as f:
            cli = json.load(f)
        py = tern.sim(tern.load(art), **kwargs)
        self.assertEqual(deterministic(py), deterministic(cli))
        with open(cpath) as f:
            rows = list(csv.DictReader(f))
        per = py["per_trial"]
        spec = solved(key).spec
        self.assertEqual(len(rows), len(per["trial"]))
        for i, r in enumerate(rows):
            self.assertEqual(int(r["trial"]), per["trial"][i])
            for dd, ax in enumerate(spec.axes):
                self.assertEqual(float(r["x0_" + ax.name]), per["x0"][i, dd])
                self.assertEqual(float(r["end_" + ax.name]), per["x_end"][i, dd])
            self.assertEqual(r["success"] == "1", bool(per["success"][i]))
            self.assertEqual(r["t_goal"], "%.9g" % per["t_goal"][i] if per["t_goal"][i] >= 0 else "")
            self.assertEqual(int(r["control_steps"]), per["control_steps"][i])
            self.assertEqual(int(r["clamped_lookups"]), per["clamped_lookups"][i])
            self.assertEqual(r["start_in_goal"] == "1", bool(per["start_in_goal"][i]))
        return py

    def test_pendulum_default_protocol(self):
        py = self.check("pendulum", ["--seed", "7", "--trials", "120"], dict(seed=7, trials=120))
        self.assertEqual(py["trials"], 120)
        self.assertGreater(py["successes"], 0)

    def test_acrobot_options(self):
        self.check("acrobot",
                   ["--seed", "3", "--trials", "40", "--lookup", "vote", "--rate", "50", "--noise-angle", "0.5",
                    "--format", "blocks", "--param-scale", "m2=1.1", "--duration", "6"],
                   dict(seed=3, trials=40, lookup="vote", rate=50, noise_angle=0.5, format="blocks",
                        param_scale={"m2": 1.1}, duration=6))

    def test_bank_equals_tern_sim_bank(self):
        # A bank (tern sim --bank): the nominal pendulum policy and one solved for a 50%
        # heavier pendulum, on a heavy plant; the same metrics, and each trial's final policy.
        d = fresh_dir("bank")
        heavy_spec = tern.Spec.preset("pendulum")
        params = heavy_spec.plant_params
        params["m"] = params["m"] * 1.5
        heavy_spec.plant_params = params
        heavy = tern.solve(heavy_spec)
        hpath = os.path.join(d, "heavy.tern")
        heavy.save(hpath)
        py = self.check("pendulum", ["--seed", "4", "--trials", "30", "--param-scale", "m=1.5", "--bank", hpath],
                        dict(seed=4, trials=30, param_scale={"m": 1.5}, bank=[tern.load(hpath)]))
        self.assertEqual(list(py["per_trial"]["bank_final"]), [1] * 30)  # the heavy model predicts best
        # tern.trajectory takes the bank too: the same trial as tern.sim's, with or without it.
        nominal = tern.load(os.path.join(WORK, "sim", "pendulum.tern"))
        banked = tern.trajectory(nominal, 3, seed=4, param_scale={"m": 1.5}, bank=[heavy])
        alone = tern.trajectory(nominal, 3, seed=4, param_scale={"m": 1.5})
        self.assertEqual(banked["t_goal"], py["per_trial"]["t_goal"][3])
        self.assertFalse(np.array_equal(banked["torque"], alone["torque"]))
        # Under an actuation delay the bank's models replay the commands in flight: still tern sim's trials.
        self.check("pendulum", ["--seed", "4", "--trials", "30", "--param-scale", "m=1.5", "--delay-ticks", "1",
                                "--bank", hpath],
                   dict(seed=4, trials=30, param_scale={"m": 1.5}, delay_ticks=1, bank=[tern.load(hpath)]))
        with self.assertRaises(ValueError):
            tern.sim(solved("pendulum"), trials=2, bank=[heavy], bank_hysteresis=0)
        with self.assertRaises(TypeError):
            tern.sim(solved("pendulum"), trials=2, bank=["heavy.tern"])

    def test_trajectory_equals_tern_sim_trajectory(self):
        d = fresh_dir("traj")
        art = os.path.join(d, "p.tern")
        solved("pendulum").save(art)
        cpath = os.path.join(d, "traj.csv")
        subprocess.run([TERN, "sim", art, "--trajectory", "2", "--trajectory-csv", cpath, "--trials", "3", "-q"],
                       check=True, capture_output=True)
        tr = tern.trajectory(tern.load(art), 2)
        data = np.genfromtxt(cpath, delimiter=",", names=True)
        self.assertEqual(len(data), len(tr["t"]))
        self.assertTrue(np.allclose(data["theta"], tr["x"][:, 0], rtol=1e-11, atol=1e-11))
        self.assertTrue(np.array_equal(data["torque"].astype(np.float32), tr["torque"]))


class SolveThreads(unittest.TestCase):
    """solve releases the GIL, reports progress, and stops on Ctrl-C with a checkpoint."""

    def test_gil_released_and_ctrl_c_during_transitions(self):
        spec = specs()["acrobot"]
        count = [0]
        stop = threading.Event()

        def spin():
            while not stop.is_set():
                count[0] += 1

        # The thread's pace with the main thread idle (sleep releases the GIL).
        t = threading.Thread(target=spin)
        t.start()
        time.sleep(0.5)
        stop.set()
        t.join()
        idle_rate = count[0] / 0.5
        count[0] = 0
        stop.clear()
        t = threading.Thread(target=spin)
        d = fresh_dir("ctrlc")
        ckpt = os.path.join(d, "a.ckpt")
        phases = []

        # Ctrl-C while the transitions are computed: the solve stops after its first
        # sweep, as `tern solve` does, and writes the checkpoint.
        def progress(p):
            phases.append(p["phase"])
            if p["phase"] == "transitions" and p["fraction"] < 1 and phases.count("transitions") == 1:
                os.kill(os.getpid(), signal.SIGINT)

        t.start()
        t0 = time.monotonic()
        with self.assertRaises(KeyboardInterrupt) as cm:
            tern.solve(spec, threads=1, checkpoint=ckpt, progress=progress)
        seconds = time.monotonic() - t0
        stop.set()
        t.join()
        during = count[0]
        print("spin thread: %.0f/s idle, %.0f/s during solve (%.2f s)" % (idle_rate, during / seconds, seconds))
        # With the GIL held the spinning thread would not run at all between callbacks.
        self.assertGreater(during / seconds, 0.05 * idle_rate)
        self.assertIn("interrupted after sweep 1", str(cm.exception))
        self.assertIn("transitions", phases)
        self.assertTrue(os.path.exists(ckpt))
        # Resumed from the checkpoint: the artifact of an uninterrupted solve, byte for byte.
        a = tern.solve(spec, checkpoint=ckpt, resume=True)
        self.assertFalse(os.path.exists(ckpt))
        out = os.path.join(d, "resumed.tern")
        a.save(out)
        toml = os.path.join(d, "a.toml")
        with open(toml, "w") as f:
            f.write(spec.to_toml())
        cli = os.path.join(d, "cli.tern")
        subprocess.run([TERN, "solve", "--spec", toml, "-o", cli, "-q"], check=True, capture_output=True)
        with open(cli, "rb") as f1, open(out, "rb") as f2:
            self.assertEqual(f1.read(), f2.read())

    def test_ctrl_c_without_progress_callback_stops_the_solver(self):
        # SIGINT from another thread while no Python code runs: the solver polls the
        # signal itself. Were it not polled, the solve would finish and Python would
        # raise a plain KeyboardInterrupt afterwards, without the solver's message.
        timer = threading.Timer(0.3, lambda: os.kill(os.getpid(), signal.SIGINT))
        timer.start()
        try:
            with self.assertRaises(KeyboardInterrupt) as cm:
                tern.solve(specs()["acrobot"], threads=1)
        finally:
            timer.cancel()
        self.assertIn("interrupted after sweep", str(cm.exception))

    def test_ctrl_c_between_sweeps_and_progress_errors(self):
        spec = tern.Spec.preset("pendulum")
        d = fresh_dir("ctrlc2")
        ckpt = os.path.join(d, "p.ckpt")
        sweeps = []

        def progress(p):
            if p["phase"] == "sweep":
                sweeps.append(p["sweep"])
                if p["sweep"] == 5:
                    os.kill(os.getpid(), signal.SIGINT)

        with self.assertRaises(KeyboardInterrupt) as cm:
            tern.solve(spec, checkpoint=ckpt, progress=progress)
        self.assertIn("interrupted after sweep 5", str(cm.exception))
        self.assertEqual(sweeps, [1, 2, 3, 4, 5])
        a = tern.solve(spec, checkpoint=ckpt, resume=True)
        b = tern.solve(spec)
        self.assertEqual(a.sweeps, b.sweeps)
        self.assertTrue(np.array_equal(bits(a.values), bits(b.values)))
        self.assertTrue(np.array_equal(a.log, b.log))

        def bad(p):
            if p["phase"] == "sweep" and p["sweep"] == 3:
                raise ZeroDivisionError("from the callback")

        with self.assertRaises(ZeroDivisionError):
            tern.solve(spec, progress=bad)


class Plot(unittest.TestCase):
    """python3 -m tern.plot writes an animated GIF of a trial that moves and ends after the goal."""

    def test_gif_of_pendulum_trial(self):
        from PIL import Image, ImageChops

        d = fresh_dir("plot")
        art = os.path.join(d, "p.tern")
        solved("pendulum").save(art)
        gif = os.path.join(d, "p.gif")
        fps, after = 10, 0.5
        subprocess.run([os.environ.get("TERN_PYTHON", "python3"), "-m", "tern.plot", art, "-o", gif, "--trial", "1",
                        "--fps", str(fps), "--after", str(after), "--dpi", "40"], check=True, capture_output=True)
        tr = tern.trajectory(tern.load(art), 1)
        self.assertTrue(tr["success"])
        with Image.open(gif) as im:
            # One frame per 1/fps s from 0 to the goal time + after.
            self.assertEqual(im.n_frames, int((tr["t_goal"] + after) * fps + 1e-9) + 1)
            im.seek(0)
            first = im.convert("RGB")
            im.seek(im.n_frames - 1)
            last = im.convert("RGB")
        self.assertIsNotNone(ImageChops.difference(first, last).getbbox(), "the first and last frames are the same")


if __name__ == "__main__":
    unittest.main()
