"""tern from Python: specs, solves, artifacts, compiled-policy lookups and the simulator.

Everything here calls the same C++ code as the ``tern`` command (the module ``tern._tern``
links its libraries), so results equal the CLI's::

    import tern
    spec = tern.Spec.preset("pendulum")           # or tern.Spec.from_toml("my.toml")
    art = tern.solve(spec, progress=print)          # GIL released; Ctrl-C stops after the sweep
    art.save("pendulum.tern")                       # tern.load("pendulum.tern") reads it back
    pol = tern.Policy(art, format="packed2")        # the runtime's lookup over the compiled table
    torques = pol(art.nodes())                      # vectorised over an (n, dims) float32 array
    header = tern.compile(art, name="pendulum")     # the text `tern compile` writes
    print(tern.sim(art, trials=400, seed=1)["success_rate"])   # `tern sim --json`'s metrics

Reference:

Spec
    ``Spec.preset(name)``, ``Spec.presets()``, ``Spec.default(plant, dims)``,
    ``Spec.from_toml(text_or_path, origin=None)`` (raises :class:`SpecError`, a ValueError
    whose message is the CLI's ``file:line:col: key: problem; hint``), ``.to_toml()``,
    ``.validate()``, ``.hash``, ``.shape``, ``.node_count``, ``.nodes(half)``, and the
    fields (``name, plant, torque, dt, value, gamma, epsilon, max_sweeps, horizon,
    admissible_delta, samples_per_cell, ...``). ``plant_params``/``goal_params`` are dicts
    (assigning one updates the named values); ``axes`` is a list of :class:`Axis` copies:
    modify them and assign the list back.
solve(spec, threads=0, progress=None, checkpoint=None, checkpoint_seconds=60, resume=False)
    Value iteration with the GIL released. ``progress(dict)`` gets ``phase`` ("transitions"
    with ``fraction``, or "sweep" with ``sweep, max_delta, changed, seconds, elapsed``);
    raising in it stops the solve and re-raises. Ctrl-C stops after the current sweep
    (as ``tern solve``), writes ``checkpoint`` if given and raises KeyboardInterrupt;
    ``resume=True`` continues from that checkpoint to a bit-identical artifact.
Artifact (``load(path)``, ``.save(path)``)
    ``values`` (float32), ``policy`` (int8: -1, 0, +1), ``admissible`` (uint8 kAdmit bits, or
    None) shaped as the grid, read-only views without a copy; ``log`` a structured array
    (sweep, max_delta, changed); ``grid`` a tuple of node coordinates per axis (rad, rad/s);
    ``nodes(half="stored"|"mirrored")`` the (n, dims) states of every node or of its
    reflection; ``spec``, ``hash``, ``sweeps``, ``converged``, ``solve_stats``.
Policy(artifact, format="packed2", lookup="nearest", lossless=False)
    The table ``tern compile --format`` would write, looked up by ``tern::lookup``:
    ``policy(states)`` torques, ``.signs(states)``, ``.lookup(states)`` -> (sign, torque,
    status) arrays, ``.action(state)`` -> (sign, torque, status) for one state.
    ``Policy.from_table(spec, table_bytes, encoding, lookup)`` wraps a header's table.
    Status codes: ``STATUS`` (0 ok, 1 clamped, 2 invalid, 3 bad_table, 4 reserved_code).
compile(artifact, format="packed2", name="", table_form="auto", lossless=False) -> str
sim(artifact, **options) -> dict
    ``tern sim --json``'s metrics (parsed) plus ``per_trial`` numpy arrays (the columns of
    ``tern sim --csv``). Options are ``tern sim``'s flags with underscores: trials, seed,
    duration, rate, lookup, noise_angle, noise_velocity, encoder_counts, delay_ticks,
    threads, plant_step_ms, budget_us, disturbance_rate, disturbance_torque,
    disturbance_ms, param_error, param_scale ({name: factor}), format, lossless.
trajectory(artifact, trial=0, **options) -> dict
    One trial's time series (t, x, measured, torque, in_goal, tip_height), as
    ``tern sim --trajectory``; ``tern.plot`` animates it.
"""

from ._tern import (  # noqa: F401
    Artifact,
    ArtifactError,
    Axis,
    CompileError,
    PlantError,
    Policy,
    Spec,
    SpecError,
    __version__,
    compile,
    format_version,
    load,
    load_plants,
    plants,
    sim,
    solve,
    trajectory,
)

STATUS = {0: "ok", 1: "clamped", 2: "invalid", 3: "bad_table", 4: "reserved_code"}

__all__ = [
    "Artifact", "ArtifactError", "Axis", "CompileError", "PlantError", "Policy", "Spec", "SpecError",
    "STATUS", "compile", "load", "load_plants", "plants", "sim", "solve", "trajectory",
]
