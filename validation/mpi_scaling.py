#!/usr/bin/env python3
"""Strong scaling of MPI on this machine: each case as 1 rank x 1 thread, 2 ranks x 1 thread with
the particles cut among the ranks (stage 2, `run.domains = true`) and replicated on both (stage 1,
`run.domains = false`), and 1 rank x 2 threads, with byte-identical outputs checked between them.

    cargo build --release --features mpi
    python3 validation/mpi_scaling.py [--bin target/release/frozenflux] [--quick] [--only NAME,...]
                                      [--results NAME] [--note TEXT]

Cases: Evrard with 10^5 particles to t = 0.25 (`problem evrard`), and the paper-size set-up
(examples/dbl99-homogeneous.toml: 50,061 gas + 50,061 DM + 20,144 boundary) from z = 15 for its
first 30 steps (to z ~ 11; `run.max_steps`, which ends the run with a checkpoint and exit status 1),
and GADGET-2's lcdm_gas example (2 x 32^3, TreePM in a periodic comoving box) z = 10 -> 0.
Every run is under `/usr/bin/time -v` (user CPU includes every rank; peak RSS is the largest
single process, i.e. per rank). The 2-rank runs set OMPI_MCA_mpi_yield_when_idle=1 and print
the communication (`MPI: ... MB received by rank 0`), which goes into the table per step.

Time it alone on the machine: no build, test, helper or second run beside it.
"""
import argparse
import hashlib
import json
import math
import os
import re
import subprocess
import sys
import tempfile
from pathlib import Path

from results_io import ROOT, time_log_stats, write_results

# (ranks, threads per rank, particle layout among the ranks: run.domains, or None for one rank)
CONFIGS = [(1, 1, None), (2, 1, "domains"), (2, 1, "replicated"), (1, 2, None)]
PAPER_PARTICLES = 50061 + 50061 + 20144
EVRARD_PARTICLES = 1e5  # `problem evrard --n 100000`: the stretched lattice holds about that many


def cases(quick):
    """(name, arguments after the binary, files compared between configurations)."""
    ex = ROOT / "examples"
    evrard = ["problem", "evrard", "--n", "3000" if quick else "100000", "--t-end", "0.05" if quick else "0.25"]
    paper = ["run", str(ex / "dbl99-homogeneous.toml"), "--set", f"run.max_steps={2 if quick else 30}",
             "--set", "analysis.after_run=false"]
    lcdm = ["run", str(ex / "gadget2-lcdm_gas.toml"), "--set", "analysis.after_run=false"]
    if quick:
        lcdm += ["--set", "cosmology.z_final=9.5", "--set", "output.redshifts=[9.5]"]
    # (name, arguments, compared files, layouts the driver has)
    return [("evrard_1e5", evrard, ["final.csv", "energies.csv"], {"domains", "replicated"}),
            # (energies only: a cut run writes one checkpoint per rank)
            ("paper_size_30_steps", paper, ["energies.csv"], {"domains", "replicated"}),
            ("lcdm_gas", lcdm, ["energies.csv"], {"domains", "replicated"})]


def digest(out, files):
    """md5 over the compared output files (None when one is missing)."""
    h = hashlib.md5()
    for f in files:
        p = Path(out) / f
        if not p.exists():
            return None
        h.update(p.read_bytes())
    return h.hexdigest()


def run(binary, args, ranks, threads, layout, d):
    """One timed run in directory d: (wall, user, rss, steps, kB per step or None, output dir)."""
    out = Path(d) / "out"
    cmd = ["/usr/bin/time", "-v"]
    env = dict(os.environ)
    if ranks > 1:
        cmd += ["mpirun", "--oversubscribe", "-np", str(ranks)]
        if os.geteuid() == 0:
            cmd.insert(3, "--allow-run-as-root")
        env["OMPI_MCA_mpi_yield_when_idle"] = "1"
    cmd += [binary] + args + ["--out", str(out), "--set", f"run.threads={threads}"]
    if layout is not None:
        cmd += ["--set", f"run.domains={'true' if layout == 'domains' else 'false'}"]
    p = subprocess.run(cmd, cwd=d, capture_output=True, text=True, env=env)
    text = p.stdout + p.stderr
    stopped = re.search(r"stopped after run.max_steps = (\d+) steps", text)
    if p.returncode != 0 and not (p.returncode == 1 and stopped):
        raise SystemExit(f"mpi_scaling: {' '.join(cmd)} failed (exit {p.returncode}):\n{text[-2000:]}")
    steps, wall, user, rss = time_log_stats(text)
    if steps is None and stopped:
        steps = int(stopped.group(1))
    if steps is None:
        m = re.search(r'"steps": (\d+)', text)
        steps = int(m.group(1)) if m else None
    m = re.search(r"\(([\d.]+) kB per step\)", text)
    w = re.search(r"time inside exchanges per rank \[s\]: ([\d. ]+)", text)
    return wall, user, rss, steps, float(m.group(1)) if m else None, w.group(1).strip() if w else None, out


# Assumptions of the projection (stated in its notes): an interconnect of BANDWIDTH bytes/s per
# node and LATENCY s per message stage (log2 P stages per all-gather), EXCHANGES all-gathers per
# step (density, force, gravity walk, stop flag), NODE_MEMORY bytes per node, 10^6 particles
# per node, and cost, bytes and memory per step proportional to the particle number.
BANDWIDTH, LATENCY, EXCHANGES, NODE_MEMORY, PER_NODE = 10e9, 2e-6, 4, 24 * 2**30, 1e6


def projection(rows, n0):
    """Weak-scaling projection of stage 1 from the paper-size rows (1x1, 2x1): a list of rows
    (nodes, particles, memory per rank GB, compute s/step, communication s/step, efficiency)."""
    one = next(r for r in rows if r[0].startswith("paper") and r[1] == 1 and r[2] == 1)
    two = next(r for r in rows if r[0].startswith("paper") and r[1] == 2 and r[2] == 1)
    steps = one[7]
    t1 = one[4] / steps  # s per step, one rank
    serial = min(1.0, max(0.0, 2 * two[4] / one[4] - 1))  # the part every rank repeats (Amdahl)
    bytes_pp = two[9] * 1e3 / (n0 / 2)  # bytes a rank receives per remote particle per step
    mem_pp = one[8] * 2**20 / n0
    out = []
    base = None
    for nodes in [1, 2, 64, 256, 1024]:
        n = PER_NODE * nodes
        comp = t1 * n / n0 * (serial + (1 - serial) / nodes)
        comm = 0.0 if nodes == 1 else (nodes - 1) / nodes * n * bytes_pp / BANDWIDTH + EXCHANGES * LATENCY * math.log2(nodes)
        total = comp + comm
        base = base or total
        mem = mem_pp * n / 1e9
        out.append([nodes, n, mem, "yes" if mem * 1e9 <= NODE_MEMORY else "no", comp, comm, base / total])
    notes = (f"Stage 1 projected from the paper-size rows above: {t1:.3f} s per step on one rank for {n0:,} "
             f"particles, a repeated (serial) share {serial:.2f} of it (from the 2-rank wall time), "
             f"{bytes_pp:.0f} bytes received per remote particle per step, {mem_pp:.0f} bytes per "
             f"particle per rank. Assumed: 10^6 particles per node, {BANDWIDTH / 1e9:.0f} GB/s and "
             f"{LATENCY * 1e6:.0f} us per message stage, {EXCHANGES} all-gathers per step, {NODE_MEMORY / 2**30:.0f} GiB "
             "per node, everything per step proportional to N. Efficiency = time per step on one node "
             "(10^6 particles) / time per step on P nodes (P x 10^6): 1 would be perfect weak scaling.")
    return out, notes


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--bin", default=str(ROOT / "target" / "release" / "frozenflux"))
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--only", default="")
    ap.add_argument("--results", default="")
    ap.add_argument("--note", default="")
    ap.add_argument("--project-only", action="store_true",
                    help="recompute the projection from validation/results/mpi_scaling.json")
    a = ap.parse_args()
    if a.project_only:
        return write_projection(json.loads((ROOT / "validation/results/mpi_scaling.json").read_text())["rows"])
    only = set(filter(None, a.only.split(",")))
    rows = []
    print("| case | ranks | threads | layout | wall [s] | user CPU [s] | speed-up vs 1x1 (wall) | steps | peak RSS per rank [MB] | exchanged per step, rank 0 [kB] | time inside exchanges per rank [s] | outputs identical to 1x1 |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    for name, args, files, layouts in cases(a.quick):
        if only and name not in only:
            continue
        base_wall, base_digest = None, None
        for ranks, threads, layout in CONFIGS:
            if layout is not None and layout not in layouts:
                continue
            with tempfile.TemporaryDirectory() as d:
                wall, user, rss, steps, kb, waits, out = run(a.bin, args, ranks, threads, layout, d)
                dig = digest(out, files)
            if base_wall is None:
                base_wall, base_digest = wall, dig
            same = "yes" if dig is not None and dig == base_digest else "NO"
            row = [name, ranks, threads, layout or "–", wall, user, base_wall / wall, steps, rss, kb, waits, same]
            rows.append(row)
            cells = ["–" if v is None else (f"{v:.2f}" if isinstance(v, float) else str(v)) for v in row]
            print("| " + " | ".join(cells) + " |", flush=True)
    if a.results:
        cols = [("case", ""), ("ranks", "d"), ("threads", "d"), ("layout", ""), ("wall [s]", ".1f"), ("user CPU [s]", ".1f"),
                ("speed-up vs 1x1 (wall)", ".2f"), ("steps", "d"), ("peak RSS per rank [MB]", ".0f"),
                ("exchanged per step, rank 0 [kB]", ".0f"), ("time inside exchanges per rank [s]", ""),
                ("outputs identical to 1 rank x 1 thread", "")]
        shown = [x for x in sys.argv[1:] if x not in ("--results", a.results, "--note", a.note)]
        notes = "quick mode: not a benchmark. " if a.quick else ""
        write_results(a.results, "python3 validation/mpi_scaling.py " + " ".join(shown), cols, rows, notes + a.note)
        if any(r[0].startswith("paper") for r in rows) or any(r[3] == "domains" for r in rows):
            write_projection(rows)


# Stage 2's projection: collectives per step (measured on Evrard 10^5 on 2 ranks: 4,770 in 50
# steps with the binary of this table, `MPI: ... exchanges` in its log), and the domain's halo
# as a cube's: 6 faces once there are 8 or more ranks (2 ranks share one face).
COLLECTIVES_PER_STEP = 95


def projection_stage2(rows, n0):
    """Weak-scaling projection of stage 2 from the Evrard rows (1x1, 2x1 with domains): rows of
    (nodes, particles, compute s/step, communication s/step, efficiency) and the notes."""
    one = next(r for r in rows if r[0].startswith("evrard") and r[1] == 1 and r[2] == 1)
    cut = next(r for r in rows if r[0].startswith("evrard") and r[1] == 2 and r[3] == "domains")
    t_pp = one[4] / one[7] / n0  # s per particle per step, one rank
    waits = [float(w) for w in str(cut[10]).split()]
    idle = max(waits) / cut[4]  # the waiting share of the slower rank's time (imbalance)
    bytes_pp = cut[9] * 1e3 / (n0 / 2)  # bytes received per own particle per step, one face
    out, base = [], None
    for nodes in [1, 2, 64, 256, 1024]:
        faces = 0 if nodes == 1 else (1 if nodes == 2 else 6)
        # the halo of a domain of PER_NODE particles against the measured one of n0/2
        halo = faces * (n0 / 2 / PER_NODE) ** (1 / 3)
        comp = t_pp * PER_NODE / (1 - idle if nodes > 1 else 1)
        comm = 0.0 if nodes == 1 else halo * bytes_pp * PER_NODE / BANDWIDTH + COLLECTIVES_PER_STEP * nodes * LATENCY
        total = comp + comm
        base = base or total
        out.append([nodes, PER_NODE * nodes, comp, comm, base / total])
    notes = (f"Stage 2 projected from the Evrard rows above: {t_pp * 1e6:.1f} us per particle per step on one rank, "
             f"{bytes_pp:.0f} bytes received per own particle per step across one cut (2 ranks of {n0 / 2:,.0f}), "
             f"the slower rank waiting {idle:.0%} of its time (imbalance, kept at every size). Assumed: 10^6 particles "
             f"per node, a domain's halo scaling as a cube's surface (6 faces from 8 ranks on, its thickness "
             f"fixed by 2h: bytes per particle x faces x (N_measured / N_domain)^(1/3)), {COLLECTIVES_PER_STEP} "
             f"collectives per step (measured), each costing ranks x {LATENCY * 1e6:.0f} us (dense all-to-all), "
             f"{BANDWIDTH / 1e9:.0f} GB/s per node. Not in the model: the outputs, which gather every particle onto "
             "rank 0, and the energies, which gather every particle's 4 energy terms onto every rank.")
    return out, notes


def write_projection(rows):
    """validation/results/mpi_projection.json (stage 1, from the paper-size rows) and
    mpi_projection_domains.json (stage 2, from the Evrard rows) from the measured rows."""
    if any(r[0].startswith("paper") and r[1] == 2 for r in rows):
        table, notes = projection(rows, PAPER_PARTICLES)
        cols = [("nodes", "d"), ("particles", ".3g"), ("memory per rank [GB]", ".1f"), ("fits a node", ""),
                ("compute per step [s]", ".3g"), ("communication per step [s]", ".3g"),
                ("weak-scaling efficiency", ".3f")]
        write_results("mpi_projection", "python3 validation/mpi_scaling.py --project-only", cols, table, notes)
    if any(r[0].startswith("evrard") and r[3] == "domains" for r in rows):
        table, notes = projection_stage2(rows, EVRARD_PARTICLES)
        cols = [("nodes", "d"), ("particles", ".3g"), ("compute per step [s]", ".3g"),
                ("communication per step [s]", ".3g"), ("weak-scaling efficiency", ".3f")]
        write_results("mpi_projection_domains", "python3 validation/mpi_scaling.py --project-only", cols, table, notes)


if __name__ == "__main__":
    main()
