"""The tables and charts of run/scaling from its run summaries (DIR/runs/*.json):
DIR/scaling.md, DIR/scaling_strong.png, DIR/scaling_memory.png, DIR/scaling_weak.png.
Exits 1 if a run is missing or a target is not met (the table says which)."""
import glob
import json
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

STAGES = ["mesh", "partition", "distribute", "assemble", "setup", "krylov", "output"]
METHODS = ["fem", "lsm", "hlsm"]
MIB = 1024.0 * 1024.0


def load(out):
    runs = {}
    for f in sorted(glob.glob(os.path.join(out, "runs", "*.json"))):
        kind = os.path.basename(f).split("_")[0]
        for r in json.load(open(f))["runs"]:
            runs.setdefault(kind, []).append(r)
    for rs in runs.values():
        rs.sort(key=lambda r: (METHODS.index(r["method"]), r["ranks"]))
    return runs


def stages(r):
    t = r["timings_s"]
    s = {k: t.get(k, 0.0) for k in ["mesh", "partition", "distribute", "assemble", "setup", "output"]}
    s["krylov"] = t["solve"] - t.get("setup", 0.0)
    return s


def total(r):
    """Every stage's seconds summed (the summary's `total`)."""
    return sum(stages(r).values())


def bytes_per_particle(r):
    """The largest rank's peak times the ranks, per particle (exact on one rank)."""
    return r["peak_memory_mib"] * MIB * r["ranks"] / r["particles"]


def table(rs, base, kind):
    head = ("| method | ranks | particles | DOFs | nnz | iterations | " + " | ".join(f"{s} s" for s in STAGES)
            + " | total s | efficiency | peak MiB (largest rank) | x one rank | bytes per particle |")
    lines = [head, "|" + "---|" * (head.count("|") - 1)]
    for r in rs:
        b = base[r["method"]]
        s = stages(r)
        seconds = total(r)
        if kind == "weak":
            eff = total(b) / seconds
        else:
            eff = total(b) / (r["ranks"] * seconds)
        lines.append(
            f"| {r['method']} | {r['ranks']} | {r['particles']} | {r['dofs']} | {r['nnz']:.3g} | "
            f"{r['ksp']['iterations']} | " + " | ".join(f"{s[k]:.2f}" for k in STAGES)
            + f" | {seconds:.2f} | {eff:.2f} | {r['peak_memory_mib']:.0f} | "
            f"{r['peak_memory_mib'] / b['peak_memory_mib']:.2f} | {bytes_per_particle(r):.0f} |")
    return lines


def memory_by_phase(rs, key="memory_mib"):
    phases = ["mesh", "partition", "distribute", "assemble", "solve", "output"]
    lines = ["| method | ranks | particles | " + " | ".join(f"after {p} MiB" for p in phases) + " |",
             "|" + "---|" * (len(phases) + 3)]
    for r in rs:
        m = r.get(key, {})
        lines.append(f"| {r['method']} | {r['ranks']} | {r['particles']} | "
                     + " | ".join(f"{m.get(p, 0.0):.0f}" for p in phases) + " |")
    return lines


def partition_lines(rs):
    lines = ["| method | ranks | partitioner | edge cut | ghost fraction | imbalance |", "|---|---|---|---|---|---|"]
    for r in rs:
        p = r.get("partition") or {}
        if r["ranks"] > 1 and p:
            lines.append(f"| {r['method']} | {r['ranks']} | {p['partitioner']} | {p['edge_cut']} of {p['edges']} "
                         f"| {p['ghost_fraction']:.4f} | {p['imbalance']:.4f} |")
    return lines


def chart_strong(rs, path):
    fig, axes = plt.subplots(1, len(METHODS), figsize=(15, 4.5), sharey=False)
    for ax, m in zip(axes, METHODS):
        mine = [r for r in rs if r["method"] == m]
        bottom = [0.0] * len(mine)
        x = [str(r["ranks"]) for r in mine]
        for st in STAGES:
            v = [stages(r)[st] for r in mine]
            ax.bar(x, v, bottom=bottom, label=st)
            bottom = [b + y for b, y in zip(bottom, v)]
        ax.set_title(f"{m}: {mine[0]['particles']:.3g} particles" if mine else m)
        ax.set_xlabel("ranks (3, 4, 8 share 2 cores)")
        ax.set_ylabel("seconds (slowest rank)")
    axes[0].legend(fontsize=8)
    fig.suptitle("Strong scaling: time per stage, beam")
    fig.tight_layout()
    fig.savefig(path, dpi=100)


def chart_memory(groups, path):
    fig, ax = plt.subplots(figsize=(7, 4.5))
    for label, rs in groups:
        for m in METHODS:
            mine = [r for r in rs if r["method"] == m]
            if mine:
                ax.plot([r["ranks"] for r in mine], [r["peak_memory_mib"] for r in mine], "o-",
                        label=f"{label} {m} ({mine[0]['particles']:.2g} particles)")
    ax.set_xlabel("ranks")
    ax.set_ylabel("peak MiB of the largest rank")
    ax.set_title("Peak memory per rank")
    ax.set_ylim(bottom=0)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=100)


def chart_weak(rs, base, path):
    fig, ax = plt.subplots(figsize=(7, 4.5))
    for m in METHODS:
        mine = [r for r in rs if r["method"] == m]
        if mine:
            ax.plot([r["ranks"] for r in mine], [total(base[m]) / total(r) for r in mine],
                    "o-", label=m)
    ax.axhline(1.0, color="grey", lw=0.8)
    ax.set_xlabel("ranks (4 share 2 cores)")
    ax.set_ylabel("weak efficiency T(1) / T(p)")
    ax.set_title("Weak scaling: fixed particles per rank")
    ax.set_ylim(bottom=0)
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=100)


def main(out):
    runs = load(out)
    md = ["# Scaling runs (run/scaling)", ""]
    failed = False
    for kind in ["strong", "memory", "weak"]:
        rs = runs.get(kind, [])
        base = {r["method"]: r for r in rs if r["ranks"] == min(x["ranks"] for x in rs)} if rs else {}
        if not rs:
            md += [f"No {kind} runs.", ""]
            failed = True
            continue
        md += [f"## {kind.capitalize()}", ""] + table(rs, base, kind) + [""]
        md += ["Peak memory of the largest rank at the end of each phase:", ""] + memory_by_phase(rs) + [""]
        md += ["Resident memory of the largest rank at the end of each phase (what it then holds):", ""]
        md += memory_by_phase(rs, "resident_mib") + [""]
        md += ["Partitions:", ""] + partition_lines(rs) + [""]
        if kind == "strong":
            chart_strong(rs, os.path.join(out, "scaling_strong.png"))
        if kind == "weak":
            chart_weak(rs, base, os.path.join(out, "scaling_weak.png"))
    chart_memory([(k, runs.get(k, [])) for k in ["strong", "memory"]], os.path.join(out, "scaling_memory.png"))
    parts = sorted(runs.get("partitioners", []), key=lambda r: (r["ranks"], r["partition"]["partitioner"]))
    if parts:
        md += ["## Partitioners (fem)", "",
               "| ranks | partitioner | particles | edge cut | ghost fraction | imbalance | partition s | iterations "
               "| total s | peak MiB (largest rank) |", "|---|---|---|---|---|---|---|---|---|---|"]
        for r in parts:
            p = r["partition"]
            md.append(f"| {r['ranks']} | {p['partitioner']} | {r['particles']} | {p['edge_cut']} of {p['edges']} "
                      f"| {p['ghost_fraction']:.4f} | {p['imbalance']:.4f} | {r['timings_s']['partition']:.2f} "
                      f"| {r['ksp']['iterations']} | {total(r):.2f} | {r['peak_memory_mib']:.0f} |")
        md.append("")
    md += ["## Targets", ""]
    mem = {r["ranks"]: r for r in runs.get("memory", [])}
    if 1 in mem and 4 in mem:
        ratio = mem[4]["peak_memory_mib"] / mem[1]["peak_memory_mib"]
        ok = ratio <= 0.35
        failed |= not ok
        md.append(f"- fem at {mem[1]['particles']:.3g} particles: the largest rank's peak memory on 4 ranks is "
                  f"{ratio:.2f}x the one-rank peak (target <= 0.35): {'met' if ok else 'NOT met'}")
        for lean in runs.get("memorylean", []):
            lr = lean["peak_memory_mib"] / mem[1]["peak_memory_mib"]
            md.append(f"  - with `-matptap_via allatonce` on {lean['ranks']} ranks: {lean['peak_memory_mib']:.0f} MiB, "
                      f"{lr:.2f}x, GAMG set-up {lean['timings_s']['setup']:.1f} s against "
                      f"{mem[4]['timings_s']['setup']:.1f} s with the default product")
    for r in runs.get("strong", []):
        if r["ranks"] == 2:
            t = r["timings_s"]
            share = (t["mesh"] + t["partition"] + t.get("distribute", 0.0)) / total(r)
            ok = share <= 0.10
            failed |= not ok
            md.append(f"- {r['method']} at {r['particles']:.3g} particles on 2 ranks: mesh + partition + distribute "
                      f"are {100 * share:.1f} % of the total (target <= 10 %): {'met' if ok else 'NOT met'}")
    open(os.path.join(out, "scaling.md"), "w").write("\n".join(md) + "\n")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1]))
