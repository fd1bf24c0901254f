"""Digests of fixed-seed runs, to prove that a refactor changed no result.

    python tools/fixed_seed_digest.py OUT.json            # run every case, write the digests
    python tools/fixed_seed_digest.py OUT.json --check REF.json   # and compare with an earlier file
    python tools/fixed_seed_digest.py OUT.json --content          # rows only, not their row groups
    ... --without-new-columns     # leave the columns added since out (see NEW_COLUMNS)

Each case is a shipped config (or a benchmark workload) with a fixed seed and
overrides. A file's digest is the SHA-256 of its Arrow IPC stream with the
schema's and fields' key-value metadata removed (they hold the config,
provenance and column descriptions, which a refactor may legitimately change); run.json contributes
its counters, final metrics and row counts. Run it on the commit before and
after a change: identical digests mean identical files, bit for bit.

The commit before can be a ``git worktree`` beside this one: the tool imports cosim, cosim.models
and cosim.analysis from the checkout it lies in (an editable install's import hook would map
the last two to the folder it was installed from, so the earlier commit would run the new
models), and stops, naming the module, if any cosim module of the runs came from elsewhere.
"""

from __future__ import annotations

import hashlib
import json
import sys
import tempfile
import time
from pathlib import Path

import pyarrow as pa
import pyarrow.parquet as pq

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))


def _this_checkout() -> None:
    """Import cosim, cosim.models and cosim.analysis from this checkout, not from an installed
    (or editable) cosim: the repository's models/ and analysis/ folders are installed inside the
    cosim namespace, and an editable install's import hook maps them to the folder it was
    installed from, so a worktree of the commit before a change would otherwise run that change's
    models. Checked again after the runs (``_check_checkout``)."""
    import importlib.util

    import cosim

    if Path(cosim.__file__).resolve().parent != ROOT / "cosim":
        sys.exit(f"fixed_seed_digest: cosim imported from {cosim.__file__}, not from {ROOT}")
    for sub in ("models", "analysis"):
        spec = importlib.util.spec_from_file_location(f"cosim.{sub}", ROOT / sub / "__init__.py",
                                                      submodule_search_locations=[str(ROOT / sub)])
        mod = importlib.util.module_from_spec(spec)
        sys.modules[f"cosim.{sub}"] = mod
        spec.loader.exec_module(mod)
        setattr(cosim, sub, mod)


def _check_checkout() -> None:
    """Every cosim module the runs used came from this checkout."""
    for name, mod in list(sys.modules.items()):
        f = getattr(mod, "__file__", None)
        if (name == "cosim" or name.startswith("cosim.")) and f and ROOT not in Path(f).resolve().parents:
            sys.exit(f"fixed_seed_digest: {name} was imported from {f}, not from {ROOT}")


_this_checkout()

from cosim.config import load_config  # noqa: E402
from cosim.runs.bench import POINT, workload_config  # noqa: E402
from cosim.runs.runner import run_experiment  # noqa: E402

PAPER = ROOT / "experiments" / "paper"
IDEAL = ['engine="des"', 'medium.channel="ideal"', "beacon.period_s=1.0", 'beacon.phase="zero"',
         "receiver.entry_timeout_s=1.0", 'sharing.mode="oracle"', 'receiver.quality="exact"']


def _bench(workload, n, duration_s, *sets):
    return workload_config(workload, n, duration_s, sets=POINT + tuple(sets))


def cases():
    out = {}
    for p in sorted(PAPER.glob("*.toml")):
        out[p.stem] = (lambda p=p: load_config(p, []))
    for s in (2, 3):
        out[f"fig6_cosim_seed{s}"] = lambda s=s: load_config(PAPER / "fig6_cosim.toml", [f"seed={s}"])
    out["fig6_cosim_flood"] = lambda: load_config(PAPER / "fig6_cosim.toml", ["seed=4", 'sharing.mode="flood"'])
    out["fig6_cosim_flood_zero_phase"] = lambda: load_config(PAPER / "fig6_cosim.toml", [
        "seed=2", 'sharing.mode="flood"', 'beacon.phase="zero"', 'medium.jitter="none"', "time.duration_s=200.0"])
    out["fig6_cosim_oracle_off_90"] = lambda: load_config(PAPER / "fig6_cosim.toml", [
        "seed=5", 'sharing.mode="oracle"', "jamming.areas.0.active_s=[0.0, 90.0]", "time.duration_s=200.0"])
    out["fig6_cosim_all_admission_phi"] = lambda: load_config(PAPER / "fig6_cosim.toml", [
        "seed=6", 'receiver.admission="all"', 'detection.isolation_test="phi"', "time.duration_s=200.0",
        "receiver.extrapolate=true"])
    out["fig6_cosim_unit_gradient"] = lambda: load_config(PAPER / "fig6_cosim.toml", [
        "seed=7", 'controller.gradient.direction="unit"', 'controller.movement.repeat="once"',
        "time.duration_s=200.0", 'logging.packets="sampled"'])
    out["fig6_ideal_des"] = lambda: load_config(PAPER / "fig6.toml", IDEAL)
    out["fig2_ideal_des"] = lambda: load_config(PAPER / "fig2.toml", IDEAL)
    out["fig6_sync_lockstep"] = lambda: load_config(PAPER / "fig6.toml", ['lockstep.update="synchronous"'])
    out["fig4_phi_lockstep"] = lambda: load_config(PAPER / "fig4.toml", ['detection.isolation_test="phi"'])
    out["swarm_100_all_packets"] = lambda: _bench("swarm", 100, 20.0, 'logging.packets="all"')
    out["swarm_300"] = lambda: _bench("swarm", 300, 20.0)
    out["comm_unit_disk_50_sampled"] = lambda: _bench("comm-unit-disk", 50, 5.0, 'logging.packets="sampled"')
    out["comm_unit_disk_50_zero_phase"] = lambda: _bench("comm-unit-disk", 50, 5.0, 'beacon.phase="zero"')
    radio = ROOT / "experiments" / "radio"
    out["fig6_sinr_200s"] = lambda: load_config(radio / "fig6_sinr.toml", ["time.duration_s=200.0"])
    out["jammer_reactive_flood_prr"] = lambda: load_config(radio / "jammer_reactive.toml", [
        "time.duration_s=100.0", 'sharing.mode="flood"', 'receiver.quality="prr"', 'medium.sinr.fading="rayleigh"',
        "medium.sinr.shadowing_sigma_db=4.0", 'beacon.timing="poisson"'])
    out["congestion_3s_aloha"] = lambda: load_config(radio / "congestion.toml", ["time.duration_s=3.0",
                                                                                  'medium.mac="aloha"'])
    return out


#: columns added since the first digests: packets.parquet's of the shared-channel radio (the paper
#: channel fills them from its other columns, tests/integration/test_sinr_runs.py) and
#: events.parquet's waypoint index (null without waypoint missions). Left out of the digest with
#: ``--without-new-columns``, so that the files of commits before and after them compare.
NEW_COLUMNS = ("t_gen_s", "cause", "sinr_db", "interferer_agent", "interferer_jammer", "waypoint", "energy_j",
               "z_m", "vz_mps", "bytes_on_air")
WITHOUT_NEW = "--without-new-columns" in sys.argv
#: ``--content``: the rows only, whatever their split into Parquet row groups (each column as one
#: chunk, dictionary columns as their values), so that a change of the split alone compares equal
CONTENT = "--content" in sys.argv


def digest_table(path: Path) -> str:
    t = pq.read_table(path)
    if WITHOUT_NEW:
        t = t.drop_columns([c for c in NEW_COLUMNS if c in t.column_names])
    # data, names and types only: schema and field metadata hold descriptions and provenance
    t = t.cast(pa.schema([pa.field(f.name, f.type, f.nullable) for f in t.schema]))
    if CONTENT:
        plain = [pa.field(f.name, f.type.value_type if pa.types.is_dictionary(f.type) else f.type, f.nullable)
                 for f in t.schema]
        t = t.cast(pa.schema(plain)).combine_chunks()
    sink = pa.BufferOutputStream()
    with pa.ipc.new_stream(sink, t.schema) as w:
        w.write_table(t)
    return hashlib.sha256(sink.getvalue().to_pybytes()).hexdigest()


def main(argv):
    out = Path(argv[0])
    ref = json.loads(Path(argv[argv.index("--check") + 1]).read_text()) if "--check" in argv else None
    only = argv[argv.index("--only") + 1].split(",") if "--only" in argv else None
    result = {}
    with tempfile.TemporaryDirectory() as tmp:
        for name, make in cases().items():
            if only and name not in only:
                continue
            t0 = time.perf_counter()
            folder = Path(tmp) / name
            info = run_experiment(make(), folder)
            d = {p.name: digest_table(p) for p in sorted(folder.glob("*.parquet"))}
            d["run.json"] = {k: info.get(k) for k in ("status", "packet_counts", "event_counts", "final",
                                                      "sim_time_s", "stop_rule_first_met_s", "rows")}
            result[name] = d
            same = "" if ref is None else (" same" if ref.get(name) == d else " DIFFERENT")
            print(f"{name}: {time.perf_counter() - t0:.1f} s{same}", flush=True)
    _check_checkout()
    out.write_text(json.dumps(result, indent=1, sort_keys=True, default=str))
    if ref is not None:
        bad = [k for k in result if ref.get(k) != result[k]]
        for k in bad:
            for f in result[k]:
                if ref.get(k, {}).get(f) != result[k][f]:
                    print(f"  {k}/{f} differs")
        print("all identical" if not bad else f"{len(bad)} case(s) differ")
        return 1 if bad else 0
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
