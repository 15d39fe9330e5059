#!/usr/bin/env python3
"""Summary of run_benchmarks.sh: raw.jsonl -> summary.json and a text table (stdout).

Roofline: a kernel of intensity I = flops/bytes per bond attains at most
min(peak_flops, I * stream_bandwidth); the fraction reported is achieved / that bound,
with the binding roof named. Cost exponent: least-squares slope of log(s/step) vs log(N).
"""
import json
import math
import sys


def fit_exponent(xs, ys):
    lx = [math.log(x) for x in xs]
    ly = [math.log(y) for y in ys]
    n = len(lx)
    mx, my = sum(lx) / n, sum(ly) / n
    sxx = sum((a - mx) ** 2 for a in lx)
    return sum((a - mx) * (b - my) for a, b in zip(lx, ly)) / sxx if sxx > 0 else float("nan")


def main(raw_path, out_path):
    rows = [json.loads(line) for line in open(raw_path) if line.strip()]
    by = {}
    for r in rows:
        by.setdefault(r["section"], []).append(r)
    s = {"failed": [r["failed"] for r in rows if "failed" in r]}
    ok = lambda sec: [r["result"] for r in by.get(sec, []) if "result" in r]
    mach = (ok("machine") or [{}])[0]
    s["machine"] = mach
    lines = []
    if mach:
        lines.append("machine: STREAM triad %.1f GB/s (1 thread), %.1f GB/s (2); peak %.1f GFlop/s "
                     "(1 thread), %.1f GFlop/s (2)" % (
                         mach["stream_triad_bytes_per_s_1t"] / 1e9,
                         mach["stream_triad_bytes_per_s_2t"] / 1e9,
                         mach["peak_flops_1t"] / 1e9, mach["peak_flops_2t"] / 1e9))
    res = []
    lines.append("\nresidual evaluation (horizon 3.05 d)")
    lines.append("%3s %8s %6s %-14s %3s %9s %8s %7s %7s %8s %6s %s" % (
        "dim", "points", "b/pt", "model", "thr", "Mbonds/s", "speedup", "GB/s", "GFlop/s",
        "flop/B", "roof%", "bound"))
    for r in ok("residual"):
        base = {}
        for run in r["runs"]:
            t = run["threads"]
            bw = mach.get("stream_triad_bytes_per_s_%dt" % t, float("nan"))
            pk = mach.get("peak_flops_%dt" % t, float("nan"))
            gbs = run["bonds_per_s"] * run["bytes_per_bond"]
            gfl = run["bonds_per_s"] * run["flops_per_bond"]
            ai = run["flops_per_bond"] / run["bytes_per_bond"]
            bound_flops = min(pk, ai * bw)
            bound = "compute" if pk <= ai * bw else "bandwidth"
            if t == 1:
                base[run["model"]] = run["bonds_per_s"]
            sp = run["bonds_per_s"] / base.get(run["model"], float("nan"))
            e = dict(dim=r["dim"], points=r["points"], bonds=r["bonds"],
                     bonds_per_point=r["bonds_per_point"], model=run["model"], threads=t,
                     bonds_per_s=run["bonds_per_s"], speedup_vs_1t=sp,
                     bandwidth_used=gbs, bandwidth_fraction=gbs / bw, flop_rate=gfl,
                     flops_per_bond=run["flops_per_bond"], bytes_per_bond=run["bytes_per_bond"],
                     intensity=ai, roofline_fraction=gfl / bound_flops, binding_roof=bound)
            res.append(e)
            lines.append("%3d %8d %6.1f %-14s %3d %9.2f %8.2f %7.2f %7.2f %8.2f %6.1f %s" % (
                e["dim"], e["points"], e["bonds_per_point"], e["model"], t, e["bonds_per_s"] / 1e6,
                sp, gbs / 1e9, gfl / 1e9, ai, 100 * e["roofline_fraction"], bound))
    s["residual"] = res

    lam = ok("lammps")
    s["lammps"] = []
    ref3d = {(e["model"], e["threads"]): e for e in res if e["dim"] == 3 and e["points"] == 125000}
    if lam:
        lines.append("\nLAMMPS peri/lps vs ppm residual, 125k-point 3D lattice")
        for l in lam:
            if l.get("pair_s") is None:
                continue
            per_eval = l["pair_s"] / l["steps"]
            bonds = next(iter(ref3d.values()))["bonds"] if ref3d else float("nan")
            e = dict(ranks=l["ranks"], seconds_per_force=per_eval, bonds_per_s=bonds / per_eval)
            for model in ("ordinary", "correspondence"):
                ours = ref3d.get((model, l["ranks"]))
                if ours:
                    e["ppm_%s_over_lammps" % model] = ours["bonds_per_s"] / e["bonds_per_s"]
            s["lammps"].append(e)
            lines.append("  %d rank(s): LAMMPS %.2f Mbonds/s; ppm ordinary %.2fx, correspondence %.2fx"
                         % (l["ranks"], e["bonds_per_s"] / 1e6,
                            e.get("ppm_ordinary_over_lammps", float("nan")),
                            e.get("ppm_correspondence_over_lammps", float("nan"))))

    tan = ok("tangent")
    s["tangent"] = tan
    if tan:
        lines.append("\ntangent (2 delta stencil, m = 3) and CHOLMOD")
        lines.append("%3s %8s %3s %10s %9s %9s %9s %9s %9s" % (
            "dim", "points", "thr", "nnz", "assem s", "cached s", "analyz s", "factor s",
            "solve s"))
        for t in tan:
            lines.append("%3d %8d %3d %10d %9.3f %9.3f %9.3f %9.3f %9.4f" % (
                t["dim"], t["points"], t["threads"], t["nnz"], t["assemble_s"],
                t.get("cached_s", float("nan")), t["analyze_s"], t["factorize_s"],
                t["solve_s"]))

    st = ok("step")
    s["step"] = st
    if st:
        lines.append("\nquasi-static 2D steps (CHOLMOD, factorization reused), 2 threads")
        for t in st:
            lines.append("  N = %7d: %.4f s/step (first step %.3f s, %d factorization(s)); "
                         "Newton %.1f/step, later factorizations %d" % (
                             t["points"], t["seconds_per_step"], t["first_step_s"],
                             t["factorizations_first_step"], t["newton_per_step"],
                             t["factorizations_later_steps"]))
        good = [t for t in st if t["seconds_per_step"] > 0]
        if len(good) >= 2:
            s["step_cost_exponent"] = fit_exponent([t["points"] for t in good],
                                                   [t["seconds_per_step"] for t in good])
            s["first_step_cost_exponent"] = fit_exponent([t["points"] for t in good],
                                                         [t["first_step_s"] for t in good])
            lines.append("  cost exponent (s/step vs N): %.2f; first step (analyze + factorize): %.2f"
                         % (s["step_cost_exponent"], s["first_step_cost_exponent"]))

    sv = ok("solver3d")
    s["solver3d"] = sv
    if sv:
        lines.append("\n3D cracked correspondence block, rtol 1e-8, 2 threads")
        for r in sv:
            lines.append("  N = %d points (%d dofs), tangent %.0f MiB, assembly %.2f s, bond P %.2f s" % (
                r["points"], r["dofs"], r["tangent_mib"], r["tangent_assemble_s"],
                r["bond_stiffness_s"]))
            for k in ("cholmod", "pcg_bond", "jacobi_cg", "matrix_free_pcg_bond", "matrix_free_cg"):
                if k in r:
                    v = r[k]
                    setup = v.get("setup_s", v.get("factorize_s", 0.0))
                    lines.append("    %-22s iterations %5d  setup %8.2f s  solve %8.2f s" % (
                        k, v.get("iterations", 0), setup, v["solve_s"]))
    pc = ok("precond")
    s["precond"] = pc
    if pc:
        lines.append("\npcg_bond preconditioner radius (matrix-free CG to 1e-8, cracked block, 1 thread)")
        for r in pc:
            lines.append("  %dD, N = %d points, m = %g:" % (r["dofs"] // r["points"],
                                                          r["points"], r.get("m", 3)))
            for v in r["radii"]:
                if "error" in v:
                    lines.append("    r = %.2f d: %s" % (v["radius_over_d"], v["error"]))
                    continue
                lines.append("    r = %.2f d (%5.1f bonds/pt): factorize %7.2f s, apply %.4f s, "
                             "CG %3d iterations %7.2f s" % (
                                 v["radius_over_d"], v["bonds_per_point"], v["factorize_s"],
                                 v["apply_s"], v["cg_iterations"], v["cg_solve_s"]))
    if s["failed"]:
        lines.append("\nfailed: " + "; ".join(s["failed"]))
    json.dump(s, open(out_path, "w"), indent=1)
    print("\n".join(lines))


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2])
