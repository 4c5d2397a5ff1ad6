#!/usr/bin/python3
"""The preflight's acceptance figures (issue 31), against the sim's truth. Prints figures and the
command lines it ran; asserts nothing.

    nice -n 10 bench/preflight_study.py [--parts A,B,C,D] [--seeds 10] [--a-seeds 2] [--d-seeds 3]
                                        [--a-reruns 3] [--b-seeds 3] [--b-reference] [--baseline]
                                        [--workdir DIR] [--reuse]

The figures of the study's first run (2ca4635): --baseline --b-seeds 3 --b-reference, the rest at
the defaults; about 75 minutes on the 2-core machine (B about 10, C about 30).

A. the preflight's measurements against the sim truth (`scripts/sim_rig.py --preflight` with the
   encoder noise, ringing, camera clock offset and dwell set): per-sample encoder noise, ringing
   amplitude and time constant, the ringing left at the settle against the model's envelope
   A·exp(-settle_time/tau) at each move's measured settle time, the clock offset (the bracket's upper
   bound, which the judge reports) against the camera's ~clock_offset_s. A6: the preflight again on
   the last one's proposals (--preflight --use-preflight) at 1" and 3" until it says go (--a-reruns),
   and at 3" a 3-pose sweep with the proposals of the first preflight that drove with them all.
B. the near-ChArUco run at a 0.2 s dwell, its preflight and the run with the proposed values
   (`sim_rig.py --board charuco ...`; several minutes each): camera-to-camera error / reported sigma.
C. with the preflight's proposed solver.pairing values (one preflight per sim encoder noise, the A
   runs of seed 1), the paper and coverage sweeps over --seeds seeds (make_sim_bag + calibrate_bag
   through bench/seed_study.py, the preflight's own sim world): RMS over seeds of error/sigma per
   component (want 0.7-1.4). --baseline: the same with config/solver.yaml (1" assumed).
D. with the measured corner noise: the preflight's plan.measured camera-to-camera 1-sigma against
   the reported 1-sigma of the sweeps (--d-seeds seeds, RMS of the sigma's norm) at sim image noise
   1.5, 4 and 8 DN, paper and coverage plan (want within 1.5x). A diagnostic beside it: the same
   prediction with the encoder sigma per image taken as the measured mean over the pairing's window.

Every run's folder is under --workdir (default /tmp/preflight_study); --reuse takes the result of a
run whose output is already there (the command is printed all the same, marked "reused").
"""
import argparse
import json
import math
import os
import shlex
import subprocess
import sys
import time

import numpy as np
import yaml

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
PY = "/usr/bin/python3"
SIM_RIG = os.path.join(ROOT, "scripts", "sim_rig.py")
SEED_STUDY = os.path.join(ROOT, "bench", "seed_study.py")
ARC = 180.0 / math.pi * 3600.0
COMMANDS = []


def rel(p):
    p = str(p)
    return os.path.relpath(p, ROOT) if p.startswith(ROOT + os.sep) else p


def run(cmd, log, done, reuse):
    """Runs cmd (output to log) unless --reuse and `done` exists. Returns the exit code (None: reused)."""
    line = " ".join(shlex.quote(rel(c)) for c in cmd)
    if reuse and os.path.exists(done):
        print("$ %s   # reused (%s)" % (line, done), flush=True)
        COMMANDS.append(line + "   # reused")
        return None
    print("$ %s   # log %s" % (line, log), flush=True)
    COMMANDS.append(line)
    t0 = time.time()
    with open(log, "w") as f:
        rc = subprocess.call(cmd, stdout=f, stderr=subprocess.STDOUT, cwd=ROOT)
    print("  exit %d in %.0f s" % (rc, time.time() - t0), flush=True)
    return rc


def load_yaml(p):
    with open(p) as f:
        return yaml.safe_load(f)


# ------------------------------------------------------------------------------------------------
# preflights through sim_rig


def preflight(work, name, extra, reuse, again=True):
    """sim_rig.py --preflight EXTRA --output work/name; with `again` a second preflight on the first's
    proposals when a move failed (a settle tolerance inside the noise). Returns a dict: out, the
    preflight document(s) used, the first one, the run folder of the one used."""
    out = os.path.join(work, name)
    os.makedirs(work, exist_ok=True)
    pf = os.path.join(out, "preflight", "preflight.yaml")
    rc = run([PY, SIM_RIG, "--preflight", "--output", out] + extra, out + ".log", pf, reuse)
    if not os.path.exists(pf):
        print("  no %s (exit %s): see %s.log" % (pf, rc, out))
        return None
    first = load_yaml(pf)["preflight"]
    res = {"name": name, "out": out, "file": pf, "doc": first, "first": None, "extra": extra}
    m = first.get("measured") or {}
    failed = bool(m.get("failed_moves")) or any(not mv.get("success") for ax in m.get("axes") or []
                                                for mv in ax.get("moves") or [])
    if again and failed:
        out2 = out + "_again"
        pf2 = os.path.join(out2, "preflight", "preflight.yaml")
        run([PY, SIM_RIG, "--preflight", "--use-preflight", pf, "--output", out2] + extra, out2 + ".log", pf2, reuse)
        if os.path.exists(pf2):
            res.update(first=first, doc=load_yaml(pf2)["preflight"], out=out2, file=pf2)
    return res


def run_truth(out, default_world, default_tt):
    """(sim world doc, turntable config doc) of a sim_rig run folder (its copies, else the defaults)."""
    w = os.path.join(out, "sim_world_run.yaml")
    t = os.path.join(out, "turntable.yaml")
    return load_yaml(w if os.path.exists(w) else default_world), load_yaml(t if os.path.exists(t) else default_tt)


def proposed_tt_settle(out):
    """The settle section the preflight's run drove with: DIR/turntable_preflight.yaml (--use-preflight),
    DIR/turntable.yaml (--settle-dwell-s, --ringing) or config/turntable.yaml."""
    for n in ("turntable_preflight.yaml", "turntable.yaml"):
        p = os.path.join(out, n)
        if os.path.exists(p):
            return load_yaml(p)
    return load_yaml(os.path.join(ROOT, "config", "turntable.yaml"))


def fmt_pct(measured, truth):
    if not truth:
        return "   -  "
    return "%+5.0f%%" % (100.0 * (measured / truth - 1.0))


# ------------------------------------------------------------------------------------------------
# A


A_SETTINGS = [
    ("enc0.3", ["--encoder-noise-arcsec", "0.3"]),
    ("enc1", []),
    ("enc3", ["--encoder-noise-arcsec", "3"]),
    ("ring12_8_0.25", ["--ringing", "12,8,0.25"]),
    ("clock_cam1_0.03", ["--camera-clock-offset", "cam1:0.03"]),
    ("dwell0.2", ["--settle-dwell-s", "0.2"]),
    ("dwell0.2_ring12_8_0.25", ["--settle-dwell-s", "0.2", "--ringing", "12,8,0.25"]),
]


def analyse_a(res):
    """The measured figures of one preflight against the truth of its run."""
    world, tt = run_truth(res["out"], os.path.join(ROOT, "config", "sim_world.yaml"),
                          os.path.join(ROOT, "config", "turntable.yaml"))
    tt_drive = proposed_tt_settle(res["out"])
    sim = tt["sim"]
    A, F, TAU = sim["ring_amplitude_arcsec"], sim["ring_frequency_hz"], sim["ring_time_constant_s"]
    enc_truth = float(world["turntable"]["encoder_noise_arcsec"])
    offsets = {}
    ex = res["extra"]
    for i, a in enumerate(ex):
        if a == "--camera-clock-offset":
            c, v = ex[i + 1].split(":")
            offsets[c] = float(v) * 1e3
    m = res["doc"]["measured"]
    out = {"name": res["name"], "enc_truth": enc_truth, "ring": (A, F, TAU),
           "dwell": float(tt_drive["settle"]["dwell_s"]), "tol": float(tt_drive["settle"]["tolerance_arcsec"]),
           "axes": [], "moves": [], "cams": [], "verdict": res["doc"]["verdict"],
           "proposed": res["doc"].get("proposed") or {}}
    for ax in m.get("axes") or []:
        n = ax.get("noise") or {}
        out["axes"].append((ax["name"], n.get("sample_sigma_arcsec"), n.get("window_mean_sigma_arcsec"),
                            n.get("white_window_mean_sigma_arcsec")))
        for mv in ax.get("moves") or []:
            r = mv.get("ringing") or {}
            st = mv.get("settle_time_s")
            truth_left = A * math.exp(-st / TAU) if st is not None and mv.get("success") else float("nan")
            out["moves"].append({"axis": ax["name"], "success": mv.get("success"), "settle": st,
                                 "resolved": r.get("resolved"), "amp": r.get("amplitude_arcsec"),
                                 "f": r.get("frequency_hz"), "tau": r.get("time_constant_s"),
                                 "left": mv.get("left_at_settle_arcsec"), "left_truth": truth_left,
                                 "note": r.get("note", "")})
    for c in m.get("cameras") or []:
        cl = c.get("clock") or {}
        out["cams"].append((c["name"], offsets.get(c["name"], 0.0), cl.get("upper_ms"), cl.get("lower_ms"),
                            (c.get("corner_noise") or {}).get("sigma_px")))
    return out


def print_a(rows):
    print("\n=== A. The preflight's measurements against the sim truth ===")
    print("\nA1. encoder noise at standstill, per sample (truth: the sim world's turntable.encoder_noise_arcsec)")
    print("%-28s %6s %22s %22s %10s" % ("run", "truth", "outer meas. (err)", "inner meas. (err)",
                                         "window mean o/i (white)"))
    for r in rows:
        cells = []
        for name, s, wm, white in r["axes"]:
            cells.append("%6.3f\" (%s)" % (s, fmt_pct(s, r["enc_truth"])) if s is not None else "not measured")
        wms = " / ".join("%.2f (%.2f)" % (wm, wh) for _, _, wm, wh in r["axes"] if wm is not None)
        print("%-28s %5.2f\" %22s %22s   %s" % (r["name"], r["enc_truth"], cells[0] if cells else "",
                                              cells[1] if len(cells) > 1 else "", wms))
    print("\nA2. ringing of the step moves (truth: config/turntable.yaml sim, or --ringing): fitted amplitude and "
          "time constant, median [min..max] over the resolved moves")
    print("%-28s %-16s %5s %26s %26s %22s" % ("run", "truth A,f,tau", "res.", "amplitude (median err)",
                                              "tau (median err)", "frequency"))
    for r in rows:
        res = [m for m in r["moves"] if m["resolved"]]
        A, F, TAU = r["ring"]
        if not res:
            print("%-28s %4.0f\",%g Hz,%.2fs %2d/%-2d  none resolved (%s)" % (
                r["name"], A, F, TAU, 0, len(r["moves"]), "; ".join(sorted(set(m["note"] for m in r["moves"])))[:90]))
            continue
        amp = np.array([m["amp"] for m in res])
        tau = np.array([m["tau"] for m in res])
        f = np.array([m["f"] for m in res])
        print("%-28s %4.0f\",%g Hz,%.2fs %2d/%-2d %6.1f\" [%5.1f..%5.1f] %s %6.3fs [%5.3f..%5.3f] %s %5.2f [%4.2f..%4.2f] Hz" % (
            r["name"], A, F, TAU, len(res), len(r["moves"]), np.median(amp), amp.min(), amp.max(),
            fmt_pct(np.median(amp), A), np.median(tau), tau.min(), tau.max(), fmt_pct(np.median(tau), TAU),
            np.median(f), f.min(), f.max()))
    print("\nA3. the ringing left at the settle: the fit's envelope at each move's settle time against the model's "
          "A*exp(-settle_time/tau); 'judged' is the largest over the moves (what the judge compares), beside the "
          "largest truth")
    print("%-28s %6s %7s %12s %24s %24s %22s" % ("run", "dwell", "settle", "moves ok", "judged / truth (err)",
                                                 "per move err [min..max]", "within 20 %", ))
    for r in rows:
        ok = [m for m in r["moves"] if m["success"]]
        res = [m for m in ok if m["resolved"]]
        st = np.median([m["settle"] for m in ok]) if ok else float("nan")
        if not res:
            print("%-28s %5.2fs %6.2fs %5d/%-6d %s" % (r["name"], r["dwell"], st, len(ok), len(r["moves"]),
                                                        "no resolved ringing"))
            continue
        left = np.array([m["left"] for m in res])
        truth = np.array([m["left_truth"] for m in res])
        errs = left / truth - 1.0
        judged, jt = left.max(), truth.max()
        within = int(np.sum(np.abs(errs) <= 0.2))
        print("%-28s %5.2fs %6.2fs %5d/%-6d %8.3f\" / %.3f\" (%s) %+8.0f%% .. %+5.0f%% %10d of %d" % (
            r["name"], r["dwell"], st, len(ok), len(r["moves"]), judged, jt, fmt_pct(judged, jt),
            100 * errs.min(), 100 * errs.max(), within, len(res)))
    print("\nA4. camera clock: the bracket's upper bound (stamp - trigger; what the judge reports) against the "
          "camera's ~clock_offset_s (want within 2 ms); the measured corner noise")
    print("%-28s %-5s %9s %11s %9s %17s %12s" % ("run", "cam", "truth", "measured", "error", "bracket lower",
                                                 "corners px"))
    for r in rows:
        for name, truth, up, lo, cs in r["cams"]:
            print("%-28s %-5s %+7.1fms %+9.1fms %+7.1fms %+15.1fms %12.4f" % (
                r["name"], name, truth, up if up is not None else float("nan"),
                (up - truth) if up is not None else float("nan"), lo if lo is not None else float("nan"),
                cs if cs is not None else float("nan")))
    print("\nA5. verdicts and the settle proposals")
    for r in rows:
        st = ((r["proposed"].get("turntable") or {}).get("settle") or {})
        pair = ((r["proposed"].get("solver") or {}).get("pairing") or {})
        print("%-28s %-15s drove dwell %.2f s tol %g\"; proposed settle %s; pairing %s" % (
            r["name"], r["verdict"], r["dwell"], r["tol"], st or "-", pair or "-"))


def part_a(args):
    rows, runs = [], {}
    for seed in range(1, args.a_seeds + 1):
        for name, extra in A_SETTINGS:
            n = "%s_s%d" % (name, seed)
            res = preflight(os.path.join(args.workdir, "A"), n, extra + ["--seed", str(seed)], args.reuse)
            if res is None:
                continue
            runs[n] = res
            if res["first"] is not None:
                first = dict(res, doc=res["first"], name=n + " (1st)",
                             out=os.path.join(args.workdir, "A", n))
                rows.append(analyse_a(first))
                rows.append(analyse_a(dict(res, name=n + " (2nd)")))
            else:
                rows.append(analyse_a(res))
    print_a(rows)
    chains(args, runs)
    return runs


def chains(args, runs):
    """A6: a preflight again on the last one's proposals (`--preflight --use-preflight`), up to
    --a-reruns times or until it says go: do its proposals settle?"""
    print("\nA6. preflight again on the last one's proposals (sim_rig.py --preflight --use-preflight LAST), seed 1, "
          "until go or %d times" % args.a_reruns)
    print("%-24s %-15s %6s %5s %24s %12s %s" % ("run", "verdict", "dwell", "tol", "left judged / truth", "tau fit",
                                                 "proposed settle"))
    for name in ("enc1", "enc3"):
        n = "%s_s1" % name
        res = runs.get(n)
        if res is None:
            continue
        extra = dict(A_SETTINGS)[name] + ["--seed", "1"]
        chain = [(n if res["first"] is None else n + "_again", res)]
        for k in range(1, args.a_reruns + 1):
            if chain[-1][1]["doc"]["verdict"] == "go":
                break
            out = os.path.join(args.workdir, "A", "%s_use%d" % (n, k))
            pf = os.path.join(out, "preflight", "preflight.yaml")
            run([PY, SIM_RIG, "--preflight", "--use-preflight", chain[-1][1]["file"], "--output", out] + extra,
                out + ".log", pf, args.reuse)
            if not os.path.exists(pf):
                break
            chain.append((os.path.basename(out), dict(res, doc=load_yaml(pf)["preflight"], out=out, file=pf,
                                                      first=None)))
        for label, r in chain:
            a = analyse_a(dict(r, name=label))
            resd = [m for m in a["moves"] if m["resolved"]]
            j = max(resd, key=lambda m: m["left"]) if resd else None
            st = ((a["proposed"].get("turntable") or {}).get("settle") or {})
            print("%-24s %-15s %5.2fs %4g\" %10s %12s %s" % (
                label, a["verdict"], a["dwell"], a["tol"],
                "%.3f\" / %.3f\"" % (max(m["left"] for m in resd), max(m["left_truth"] for m in resd)) if resd else "-",
                "%.3f s" % j["tau"] if j else "-",
                ", ".join("%s %s" % (k, round(v, 6)) for k, v in sorted(st.items()) if k != "encoder_noise_arcsec")
                or "-"))
        if name == "enc3" and len(chain) > 1:
            # the sweep (3 poses) with the proposals of the first preflight again that drove with them all
            out = os.path.join(args.workdir, "A", "enc3_sweep_use1")
            log = out + ".log"
            rc = run([PY, SIM_RIG, "--use-preflight", chain[1][1]["file"], "--output", out, "--limit", "3"] + extra,
                     log, os.path.join(out, "turntable_preflight.yaml"), args.reuse)
            try:
                text = open(log).read()
            except OSError:
                text = ""
            tt = proposed_tt_settle(out)["settle"]
            print("  the sweep with %s's proposals (--limit 3): exit %s, drove tolerance %g\" dwell %g s; %s" % (
                chain[1][0], rc if rc is not None else "(reused)", tt["tolerance_arcsec"], tt["dwell_s"],
                "the driver did not settle (%d move attempts failed)" % sum(1 for ln in text.splitlines() if ln.startswith("pose ") and "move attempt" in ln)
                if "did not settle" in text else "settled"))


# ------------------------------------------------------------------------------------------------
# B


def summary_rows(path):
    with open(path) as f:
        s = json.load(f)
    out = []
    for p in s["camera_to_camera"]:
        e = np.concatenate([np.array(p["rotation_error_rad"]) * ARC, np.array(p["translation_error_m"]) * 1e3])
        sg = np.concatenate([np.array(p["rotation_sigma_rad"]) * ARC, np.array(p["translation_sigma_m"]) * 1e3])
        out.append((p["from"], p["to"], e, sg))
    return out, s


def part_b(args):
    work = os.path.join(args.workdir, "B")
    os.makedirs(work, exist_ok=True)
    print("\n=== B. The near-ChArUco run at a 0.2 s dwell, its preflight, the run with the preflight's values ===")
    runs = []
    d02 = os.path.join(work, "charuco_dwell0.2")
    run([PY, SIM_RIG, "--board", "charuco", "--settle-dwell-s", "0.2", "--output", d02], d02 + ".log",
        os.path.join(d02, "summary.json"), args.reuse)
    runs.append(("--settle-dwell-s 0.2", d02))
    for seed in range(2, args.b_seeds + 1):  # the same at other sim seeds (the world's default is 1)
        d = os.path.join(work, "charuco_dwell0.2_seed%d" % seed)
        run([PY, SIM_RIG, "--board", "charuco", "--settle-dwell-s", "0.2", "--seed", str(seed), "--output", d],
            d + ".log", os.path.join(d, "summary.json"), args.reuse)
        runs.append(("0.2 s, --seed %d" % seed, d))
    pf = preflight(work, "charuco_preflight_dwell0.2", ["--board", "charuco", "--settle-dwell-s", "0.2"], args.reuse,
                   again=False)
    use = os.path.join(work, "charuco_use_preflight")
    if pf is not None:
        rc = run([PY, SIM_RIG, "--board", "charuco", "--use-preflight", pf["file"], "--output", use], use + ".log",
                 os.path.join(use, "summary.json"), args.reuse)
        if rc == 5:
            print("  --use-preflight refused (exit 5): the preflight has findings its proposals do not fix")
        runs.append(("--use-preflight", use))
        print("\nthe preflight (%s): verdict %s" % (rel(pf["file"]), pf["doc"]["verdict"]))
        for f in pf["doc"]["findings"]:
            if f["verdict"] != "go" or f["item"] in ("ringing", "encoder noise", "corner noise"):
                print("  %-10s %-24s %s [%s]%s" % (f["subject"], f["item"], f["measured"], f["verdict"],
                                                   (": " + f["todo"]) if f["todo"] else ""))
        print("  proposed: %s" % json.dumps(pf["doc"].get("proposed")))
        st = [m["settle_time_s"] for ax in pf["doc"]["measured"]["axes"] for m in ax["moves"] if m.get("success")]
        print("  settle times of the step moves: %s s" % " ".join("%.2f" % x for x in st))
    if args.b_reference:
        d06 = os.path.join(work, "charuco_dwell0.6")
        run([PY, SIM_RIG, "--board", "charuco", "--output", d06], d06 + ".log", os.path.join(d06, "summary.json"),
            args.reuse)
        runs.append(("default (0.6 s)", d06))
        for seed in range(2, args.b_seeds + 1):
            d = os.path.join(work, "charuco_use_preflight_seed%d" % seed)
            if pf is not None:
                run([PY, SIM_RIG, "--board", "charuco", "--use-preflight", pf["file"], "--seed", str(seed), "--output",
                     d], d + ".log", os.path.join(d, "summary.json"), args.reuse)
                runs.append(("--use-preflight, --seed %d" % seed, d))
    groups = {}
    print("\n%-22s %-6s %-12s %-48s %-40s %8s %s" % ("run", "dwell", "pair", "error/sigma rx ry rz tx ty tz",
                                                    "rot err / sigma, trans err / sigma", "max|e/s|", "3-sigma miss"))
    for label, d in runs:
        sj = os.path.join(d, "summary.json")
        if not os.path.exists(sj):
            print("%-22s no summary.json (see %s.log)" % (label, rel(d)))
            continue
        tt = proposed_tt_settle(d)
        for a, b, e, s in summary_rows(sj)[0]:
            r = e / s
            groups.setdefault("dwell %.2f s" % tt["settle"]["dwell_s"], []).append((r, s))
            print("%-22s %5.2fs %-12s %-48s %6.2f\" / %5.2f\", %6.4f / %6.4f mm %8.2f %s" % (
                label, tt["settle"]["dwell_s"], "%s->%s" % (a, b), " ".join("%+6.2f" % x for x in r),
                np.linalg.norm(e[:3]), np.linalg.norm(s[:3]), np.linalg.norm(e[3:]), np.linalg.norm(s[3:]),
                np.abs(r).max(), "YES" if np.abs(r).max() > 3 else "no"))
        fx = intrinsics_ratios(os.path.join(d + ".log"))
        if fx:
            print("%-22s intrinsics error/sigma: %s" % ("", fx))
    print("\nper dwell, over its runs: RMS(error/sigma) of the components, the largest abs(error/sigma), the mean "
          "reported 1-sigma")
    for g, v in sorted(groups.items()):
        R = np.array([r for r, _ in v])
        S = np.array([sg for _, sg in v])
        print("  %-12s %d runs: RMS(e/s) %.2f, max %.2f, 1-sigma %.2f\", %.4f mm" % (
            g, len(v), np.sqrt((R ** 2).mean()), np.abs(R).max(), np.mean(np.linalg.norm(S[:, :3], axis=1)),
            np.mean(np.linalg.norm(S[:, 3:], axis=1))))


def intrinsics_ratios(log):
    """fx, fy error/sigma per camera from sim_rig's printout."""
    out = []
    try:
        with open(log) as f:
            for line in f:
                p = line.split()
                if len(p) == 7 and p[1] in ("fx", "fy") and p[0].startswith("cam"):
                    out.append("%s %s %s" % (p[0], p[1], p[6]))
    except OSError:
        return ""
    return ", ".join(out)


# ------------------------------------------------------------------------------------------------
# C and D: the fast path (seed_study: make_sim_bag + calibrate_bag)


def solver_with_proposals(pf, out_dir):
    from rig_preflight import files as preflight_files
    return preflight_files.apply(pf["doc"], os.path.join(ROOT, "config", "solver.yaml"), "solver", out_dir,
                                 pf["file"])


def seed_study(work, name, plan, seeds, world, config, reuse, first_seed=1):
    js = os.path.join(work, name + ".json")
    wd = os.path.join(work, name)
    run([PY, SEED_STUDY, "--plan", plan, "--seeds", str(seeds), "--first-seed", str(first_seed), "--world", world,
         "--config", config, "--workdir", wd, "--json", js], os.path.join(work, name + ".log"), js, reuse)
    if not os.path.exists(js):
        print("  no %s" % js)
        return None
    with open(js) as f:
        return json.load(f)


def world_of(pf):
    """The sim world the preflight's run measured (its copy with the noise set), or the default."""
    p = os.path.join(os.path.dirname(os.path.dirname(pf["file"])), "sim_world_run.yaml")
    return p if os.path.exists(p) else os.path.join(ROOT, "config", "sim_world.yaml")


def part_c(args, a_runs):
    work = os.path.join(args.workdir, "C")
    os.makedirs(work, exist_ok=True)
    print("\n=== C. Honest sigmas with the measured encoder noise (%d seeds) ===" % args.seeds)
    rows = []
    for name, noise in (("enc0.3", 0.3), ("enc1", 1.0), ("enc3", 3.0)):
        n = "%s_s1" % name
        extra = dict(A_SETTINGS)[name] + ["--seed", "1"]
        pf = a_runs.get(n) or preflight(os.path.join(args.workdir, "A"), n, extra, True)
        if pf is None:
            continue
        cfg = solver_with_proposals(pf, os.path.join(work, name))
        pairing = ((pf["doc"].get("proposed") or {}).get("solver") or {}).get("pairing") or {}
        configs = [("preflight", cfg, pairing)]
        if args.baseline and noise != 1.0:
            configs.append(("config 1\"", os.path.join(ROOT, "config", "solver.yaml"), {}))
        for plan in ("paper", "coverage"):
            for label, c, pr in configs:
                r = seed_study(work, "%s_%s_%s" % (name, plan, "pre" if label == "preflight" else "base"), plan,
                               args.seeds, world_of(pf), c, args.reuse)
                if r:
                    rows.append((noise, plan, label, pr, r, c))
    print("\nsigma-ratio = RMS over seeds of (error / reported sigma) per component of cam0 -> cam1 (want 0.7-1.4)")
    print("%5s %-9s %-10s %-34s %5s %-42s %7s %9s %-22s" % ("noise", "plan", "solver", "pairing (proposed)", "seeds",
                                                            "sigma-ratio rx ry rz tx ty tz", "overall",
                                                            "in 0.7-1.4", "RMS sigma rot, trans"))
    for noise, plan, label, pr, r, c in rows:
        q = np.array(r["rms_error_over_sigma"])
        S = np.array(r["sigmas"])
        rs = np.sqrt((np.sum(S[:, :3] ** 2, axis=1)).mean())
        ts = np.sqrt((np.sum(S[:, 3:] ** 2, axis=1)).mean())
        E, Sg = np.array(r["errors"]), S
        overall = np.sqrt(((E / Sg) ** 2).mean())
        within = int(np.sum((q >= 0.7) & (q <= 1.4)))
        print("%4.1f\" %-9s %-10s %-34s %5d %-42s %7.2f %6d of 6 %7.2f\", %.4f mm" % (
            noise, plan, label, ", ".join("%s %g" % kv for kv in sorted(pr.items())) or "config/solver.yaml",
            len(r["seeds"]), " ".join("%5.2f" % x for x in q), overall, within, rs, ts))
    # the angle pairing's images used: seed_study's log says nothing of refusals; a bag's images used
    return rows


def pred_pair(plan_doc, key):
    p = ((plan_doc or {}).get(key) or {}).get("camera_to_camera") or []
    return (p[0]["rotation_sigma_arcsec"], p[0]["translation_sigma_mm"]) if p else (float("nan"), float("nan"))


def part_d(args, a_runs):
    work = os.path.join(args.workdir, "D")
    os.makedirs(work, exist_ok=True)
    print("\n=== D. The plan's predicted 1-sigma with the measured corner noise against the sweeps' reported 1-sigma "
          "(%d seeds) ===" % args.d_seeds)
    rows = []
    for plan in ("paper", "coverage"):
        for dn in (1.5, 4.0, 8.0):
            name = "img%g_%s" % (dn, plan)
            extra = ["--image-noise", "%g" % dn, "--seed", "1"] + (["--plan", plan] if plan != "paper" else [])
            pf = preflight(work, name, extra, args.reuse, again=False)
            if pf is None:
                continue
            cfg = solver_with_proposals(pf, os.path.join(work, name))
            r = seed_study(work, name + "_sweep", plan, args.d_seeds, world_of(pf), cfg, args.reuse, first_seed=1)
            if not r:
                continue
            S = np.array(r["sigmas"])
            rs = np.sqrt((np.sum(S[:, :3] ** 2, axis=1)).mean())
            ts = np.sqrt((np.sum(S[:, 3:] ** 2, axis=1)).mean())
            pm = pred_pair(pf["doc"].get("plan"), "measured")
            pa = pred_pair(pf["doc"].get("plan"), "assumed")
            cs = (pf["doc"]["plan"].get("measured") or {}).get("corner_sigma_px")
            sig0 = covariance_sigma(r, os.path.join(work, name + "_sweep"), plan)
            wm = window_mean_prediction(pf["doc"], plan)
            rows.append((plan, dn, cs, pa, pm, rs, ts, sig0, wm))
    print("\npredicted: preflight.yaml plan.measured (measured corner noise) and plan.assumed (0.02 px); reported: "
          "RMS over the seeds of the norm of calibration.yaml's cam0 -> cam1 1-sigma; ratio predicted/reported "
          "(want 1/1.5 .. 1.5)")
    print("%-9s %5s %10s %26s %26s %26s %18s %17s" % ("plan", "DN", "corners px", "predicted meas. rot, trans",
                                                       "reported rot, trans", "ratio rot, trans (within)",
                                                       "assumed rot, trans", "solves' sigma0"))
    for plan, dn, cs, pa, pm, rs, ts, sig0, wm in rows:
        r1, r2 = pm[0] / rs, pm[1] / ts
        ok = sum(1 for x in (r1, r2) if 1 / 1.5 <= x <= 1.5)
        print("%-9s %5.1f %10.4f %12.2f\" %9.4f mm %12.2f\" %9.4f mm %9.2f %6.2f (%d of 2) %7.1f\" %6.3f mm %17s" % (
            plan, dn, cs or float("nan"), pm[0], pm[1], rs, ts, r1, r2, ok, pa[0], pa[1], sig0))
    print("\ndiagnostic (not the product's figure): the same prediction with the encoder sigma per image taken as the "
          "preflight's measured mean over the pairing's window (measured.axes[].noise.window_mean_sigma_arcsec, what "
          "the pairing gives each image) instead of the per-sample sigma the preflight proposes for "
          "rig.turntable.encoder_sigma_arcsec")
    print("%-9s %5s %12s %26s %26s" % ("plan", "DN", "encoder \"", "predicted rot, trans", "ratio to reported"))
    for plan, dn, cs, pa, pm, rs, ts, sig0, wm in rows:
        if wm is None:
            continue
        enc, (r, t) = wm
        print("%-9s %5.1f %11.3f\" %12.2f\" %9.4f mm %12.2f %6.2f" % (plan, dn, enc, r, t, r / rs, t / ts))
    return rows


def window_mean_prediction(doc, plan_kind):
    """(encoder sigma, (rotation, translation) 1-sigma) of the plan predicted with the measured corner noise
    and the window mean's encoder sigma; None when it cannot be made."""
    try:
        import copy
        from sweep_planner import accuracy
        from sweep_planner.plan_choice import plan_from_options
        from sweep_planner.rig import load_rig
        rig = load_rig(doc["files"]["rig"])
        ns = argparse.Namespace(plan=plan_kind, plan_file=None, corner_sigma_px=None, calibration=None,
                                max_poses=None, target_rotation_arcsec=None, target_translation_mm=None,
                                false_alarm_rate=0.01, minutes=None, operator_seconds=None, boards=None)
        cams = list(rig.cameras)
        plan = plan_from_options(rig, ns, cams).plan
        enc = max(ax["noise"]["window_mean_sigma_arcsec"] for ax in doc["measured"]["axes"]
                  if (ax.get("noise") or {}).get("measured"))
        r = copy.copy(rig)
        r.encoder_sigma_arcsec = enc
        cs = doc["plan"]["measured"]["corner_sigma_px"]
        pred = accuracy.predict_plan(r, plan, cs, cams)
        p = pred["camera_to_camera"][0]
        return enc, (math.sqrt(sum(v * v for v in p["rotation_sigma_arcsec"])),
                     math.sqrt(sum(v * v for v in p["translation_sigma_mm"])))
    except Exception as e:  # noqa: BLE001 - a diagnostic; say why not
        print("  (window-mean prediction not made: %s)" % e)
        return None


def covariance_sigma(r, wd, plan):
    """The solves' covariance_sigma_px (the corner noise they found), the seeds' range, from calibration.yaml."""
    vals = []
    for s in r["seeds"]:
        p = os.path.join(wd, "%s_%d" % (plan, s), "calibration.yaml")
        try:
            doc = load_yaml(p)
        except OSError:
            continue
        v = find_key(doc, "covariance_sigma_px")
        if v is not None:
            vals.append(float(v))
    return "%.4f-%.4f px" % (min(vals), max(vals)) if vals else "-"


def find_key(d, key):
    if isinstance(d, dict):
        if key in d:
            return d[key]
        for v in d.values():
            x = find_key(v, key)
            if x is not None:
                return x
    elif isinstance(d, list):
        for v in d:
            x = find_key(v, key)
            if x is not None:
                return x
    return None


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--parts", default="A,B,C,D")
    ap.add_argument("--seeds", type=int, default=10, help="C: seeds per sweep")
    ap.add_argument("--a-seeds", type=int, default=2, help="A: sim seeds per setting")
    ap.add_argument("--d-seeds", type=int, default=3, help="D: seeds per sweep")
    ap.add_argument("--a-reruns", type=int, default=3, help="A6: preflights again on the last one's proposals")
    ap.add_argument("--baseline", action="store_true", help="C: also with config/solver.yaml's 1\" assumption")
    ap.add_argument("--b-reference", action="store_true", help="B: also the default 0.6 s dwell run (and the "
                    "--use-preflight run at the other --b-seeds)")
    ap.add_argument("--b-seeds", type=int, default=1, help="B: the 0.2 s dwell run also at sim seeds 2..N")
    ap.add_argument("--workdir", default="/tmp/preflight_study")
    ap.add_argument("--reuse", action="store_true", help="take the results of runs already in --workdir")
    args = ap.parse_args()
    parts = set(args.parts.upper().split(","))
    os.makedirs(args.workdir, exist_ok=True)
    head = subprocess.run(["git", "-C", ROOT, "rev-parse", "--short", "HEAD"], stdout=subprocess.PIPE,
                          universal_newlines=True).stdout.strip()
    print("preflight study on %s (%s), parts %s, C seeds %d, A seeds %d, D seeds %d, work in %s" % (
        head, time.strftime("%Y-%m-%d %H:%M"), ",".join(sorted(parts)), args.seeds, args.a_seeds, args.d_seeds,
        args.workdir), flush=True)
    a_runs = {}
    if "A" in parts:
        a_runs = part_a(args)
    if "B" in parts:
        part_b(args)
    if "C" in parts:
        part_c(args, a_runs)
    if "D" in parts:
        part_d(args, a_runs)
    print("\n=== commands run ===")
    print("\n".join(COMMANDS))
    return 0


if __name__ == "__main__":
    sys.exit(main())
