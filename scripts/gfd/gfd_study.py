#!/usr/bin/env python3
"""gfd-30hz study: mrDMD damage readings on the NREL/SpectraQuest gearbox recordings.

Regenerates every number of the report:
  1. rotation / geometry estimates from the signals (no labels used),
  2. the gfd-30hz protocol (windows, delay, max_level, samples per revolution),
  3. per-window readings of the mrDMD residual r_0 (our first-bin mrDMD with PyDMD
     semantics, validated to 1e-15 against pydmd.MrDMD by validate_fastmrdmd.py),
     gearscope `detect` summaries and gearscope FFT/TSA/EMD baselines,
  4. ROC AUC healthy vs broken and leave-one-load-out conformal calibration,
  5. figures of r_0 and its envelope.

Usage:  .venv/bin/python gfd_study.py [--quick] [--jobs 2] [--no-gearscope]
Outputs (in --out, default results/ or results-quick/): estimates.json, windows.csv
(one row per window x channel), auc_lolo.csv, auc_lolo.md, figures in figs/.
"""
import argparse
import gzip
import json
import math
import os
import shutil
import subprocess
import sys
import time
from concurrent.futures import ProcessPoolExecutor

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
import numpy as np
from scipy import signal, stats

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
from fastmrdmd import first_bin_mrdmd  # noqa: E402

DATA = os.environ.get("GFD_DATA", os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "..", "shared", "data", "gfd"))
GS = os.environ.get("GEARSCOPE_BIN", os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "target", "release", "gearscope"))
LOADS = [0, 20, 40, 60, 80]
CHANNELS = ["a1", "a2", "a3", "a4"]
ALPHA = 0.05

# ---- protocol constants (machine geometry, the same for every load) ----------
SLOW_REVS_PER_DELAY = 1      # r_0 spans one revolution of the slowest periodicity (5 input revs)
SNAPSHOT_SLOW_REVS = 7       # 7 slow revolutions of snapshots (~15060, the paper's 15000 rounded)
MAX_LEVEL = 8


# ------------------------------------------------------------------ data
def load(cond, load_pct):
    cache = os.path.join(HERE, "cache", f"{cond}30hz{load_pct}.npy")
    if os.path.exists(cache):
        return np.load(cache)
    with gzip.open(os.path.join(DATA, f"{cond}30hz{load_pct}.csv.gz"), "rt") as fh:
        fh.readline()
        a = np.loadtxt(fh, delimiter=",")
    os.makedirs(os.path.dirname(cache), exist_ok=True)
    np.save(cache, a)
    return a


# ------------------------------------------------------------------ 1. estimates
def power_spectrum(a, nf=2**21):
    N = len(a)
    S = 0.0
    for c in range(a.shape[1]):
        x = a[:, c] - a[:, c].mean()
        S = S + np.abs(np.fft.rfft(x * np.hanning(N), nf)) ** 2
    return np.fft.rfftfreq(nf), S


def estimate_rotation(a):
    """Blind estimate from the 4-channel power spectrum and envelope autocorrelation."""
    f, S = power_spectrum(a)
    df = f[1] - f[0]
    N = len(a)
    m = (f > 0.05) & (f < 0.1)                       # the dominant line of these records
    i = int(np.argmax(S * m))
    y0, y1, y2 = np.log(S[i - 1:i + 2])
    fm = (i + 0.5 * (y0 - y2) / (y0 - 2 * y1 + y2)) * df
    A = np.sqrt(S)

    def lineamp(fr):
        j = int(round(fr / df))
        w = max(2, int(1.5 / (N * df)))
        return A[j - w:j + w + 1].max()

    # teeth count of the shaft whose low harmonics (1x, 2x, 3x) stand out: contrast of the
    # comb f_mesh*k/n (k = 1..3) against the half-way points
    score = {n: float(np.mean([np.log(lineamp(fm * k / n)) for k in (1, 2, 3)])
                      - np.mean([np.log(lineamp(fm * (k + 0.5) / n)) for k in (1, 2, 3)]))
             for n in range(8, 81)}
    teeth = max(score, key=score.get)
    P_in = teeth / fm
    # slowest periodicity: envelope autocorrelation at integer multiples of P_in
    env = 0.0
    for c in range(a.shape[1]):
        x = a[:, c] - a[:, c].mean()
        env = env + np.abs(signal.hilbert(x)) ** 2
    sos = signal.butter(4, 0.04, output="sos")
    env = signal.sosfiltfilt(sos, env)
    env = env - env.mean()
    nf = 2 ** int(np.ceil(np.log2(2 * N)))
    E = np.fft.rfft(env, nf)
    ac = np.fft.irfft(np.abs(E) ** 2, nf)[: 12 * int(P_in)]
    ac /= ac[0]
    acq = {q: float(ac[int(round(q * P_in)) - 3:int(round(q * P_in)) + 4].max()) for q in range(1, 9)}
    q_slow = max(acq, key=acq.get)
    # line levels (dB above the local median) at a few orders of P_in
    def db(o):
        mm = (f > o / P_in - 1.0 / N) & (f < o / P_in + 1.0 / N)
        fl = np.median(S[(f > (o - 0.5) / P_in) & (f < (o + 0.5) / P_in)])
        return float(10 * np.log10(S[mm].max() / fl))
    orders = {f"{o:g}": db(o) for o in (0.2, 1 / 3, 0.4, 1, 2, 3, 16, 31.6, 31.8, 32, 32.2, 32.4, 48, 64, 80)}
    return dict(f_mesh=fm, mesh_period=1 / fm, teeth=teeth, teeth_score_top=sorted(score.items(), key=lambda kv: -kv[1])[:3],
                P_in=P_in, env_autocorr_at_q=acq, q_slow=q_slow, T_slow=q_slow * P_in, line_db=orders)


# ------------------------------------------------------------------ readings
def kurt(x):
    return float(stats.kurtosis(x, fisher=False, bias=True))


def env_order_amp(e, P, o):
    """Modulation depth of envelope e at order o of period P (direct DFT at the exact frequency)."""
    n = np.arange(len(e))
    z = np.sum((e - e.mean()) * np.exp(-2j * np.pi * n * o / P))
    return float(2 * np.abs(z) / len(e) / e.mean())


def residual_readings(r0, x0, P_in):
    e = np.abs(signal.hilbert(r0))
    out = dict(
        kurt_e2=kurt(e ** 2),                       # = gearscope damage index definition
        resid_rms_ratio=float(np.std(r0) / np.std(x0)),
        resid_kurt=kurt(r0),
        resid_crest=float(np.max(np.abs(r0)) / np.sqrt(np.mean(r0 ** 2))),
        env_peak_median=float(e.max() / np.median(e)),
        env_o02=env_order_amp(e, P_in, 0.2),
        env_o04=env_order_amp(e, P_in, 0.4),
        env_o1=env_order_amp(e, P_in, 1.0),
        env_o3=env_order_amp(e, P_in, 3.0),
        env_in123=sum(env_order_amp(e, P_in, k) for k in (1, 2, 3)),
        resid_rms_abs=float(np.std(r0)),            # scale-dependent on purpose (contrast)
        x0_kurt=kurt(x0),
    )
    return out


# ------------------------------------------------------------------ baselines (docs/detection.md definitions)
def fft_ser(x, P, M=32, H=3, K=6):
    """Sideband energy ratio: sum of the +-1..K shaft-order sideband amplitudes of the first H mesh
    harmonics over the harmonics' amplitudes; each line = largest bin within +-1 bin (no window)."""
    N = len(x)
    A = np.abs(np.fft.rfft(x)) * 2 / N

    def line(f):
        j = int(round(f * N))
        return A[max(j - 1, 0):j + 2].max()
    fm, fs_ = M / P, 1 / P
    main = sum(line(h * fm) for h in range(1, H + 1))
    side = sum(line(h * fm + s * k * fs_) for h in range(1, H + 1) for k in range(1, K + 1) for s in (-1, 1))
    return float(side / main)


def tsa_average(x, P):
    """MATLAB tsa with a scalar period P (samples): N = round(P) points per segment, linear interpolation,
    K = floor((n-1)/P) whole segments."""
    n = len(x)
    K = int(np.floor((n - 1) / P))
    N = int(round(P))
    t = np.arange(K)[:, None] * P + np.arange(N)[None, :] * (P / N)
    return np.interp(t.ravel(), np.arange(n), x).reshape(K, N).mean(0)


def difference_signal(y, M, sidebands=1):
    Y = np.fft.rfft(y)
    N = len(y)
    h = 1
    while h * M <= N // 2:
        for s in range(-sidebands, sidebands + 1):
            k = h * M + s
            if 0 < k < len(Y):
                Y[k] = 0
        h += 1
    return np.fft.irfft(Y, N)


def tsa_fm4(x, P, M=32):
    return kurt(difference_signal(tsa_average(x, P), M, 1))


def emd_env_kurt(imf1, mesh_period):
    trim = int(round(mesh_period))
    e = np.abs(signal.hilbert(imf1))[trim:len(imf1) - trim]
    return kurt(e)


# ------------------------------------------------------------------ gearscope
def gs_available():
    if not os.path.exists(GS):
        return False
    try:
        return subprocess.run([GS, "--help"], capture_output=True, timeout=60).returncode == 0
    except Exception:
        return False


def write_csv(path, w):
    if not os.path.exists(path):
        tmp = path + ".tmp"
        np.savetxt(tmp, w, delimiter=",", header="a1,a2,a3,a4", comments="", fmt="%.6g")
        os.replace(tmp, path)


def run(cmd, timeout=1800):
    t = time.time()
    p = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)
    return p.returncode, p.stderr.strip().splitlines()[-1:] if p.stderr else [], time.time() - t


def gs_detect(csv, ch, d, L, spr, outdir):
    summ = os.path.join(outdir, "summary.json")
    if not os.path.exists(summ):
        rc, err, dt = run([GS, "detect", csv, "--column", ch, "--delay", str(d), "--max-level", str(L),
                           "--engine", "dense", "--no-figures", "--samples-per-rev", f"{spr:.3f}", "--out", outdir])
        if rc != 0:
            return dict(gs_error=" ".join(err)[:200])
    with open(summ) as fh:
        s = json.load(fh)
    out = dict(gs_damage_index=s.get("damage_index"))
    ev = s.get("events")
    out["gs_n_events"] = len(ev) if isinstance(ev, list) else None
    lv = s.get("levels") or s.get("mrdmd", {}).get("levels")
    if isinstance(lv, list) and lv and isinstance(lv[0], dict):
        out["gs_rank0"] = lv[0].get("rank")
        out["gs_slow_total"] = sum((x.get("slow_modes") or x.get("n_slow") or x.get("slow") or 0) for x in lv)
    feats = (s.get("detection") or {}).get("features") or {}
    for k, v in feats.items():
        if isinstance(v, (int, float)):
            out[f"gs_feat_{k}"] = v
    rp = os.path.join(outdir, "residual.npy")
    if os.path.exists(rp):
        out["_gs_residual"] = rp
    return out


def gs_emd_imf1(csv, ch, P_in, outdir):
    """IMF 1 from `gearscope baseline emd` (PyEMD-exact EMD); None if it fails."""
    p = os.path.join(outdir, "imfs.npy")
    if not os.path.exists(p):
        rc, err, dt = run([GS, "baseline", "emd", csv, "--column", ch, "--period", f"{P_in:.3f}",
                           "--mesh-period", f"{P_in / 32:.5f}", "--out", outdir])
        if rc != 0:
            return None
    return np.load(p)[0]


def pyemd_imf1(y):
    from PyEMD import EMD
    return EMD().emd(np.asarray(y, float), max_imf=1)[0]


# ------------------------------------------------------------------ one window
def process_window(job):
    (cond, load_pct, widx, start, W, d, P_in, mr_channels, bl_channels, use_gs, scratch) = job
    a = load(cond, load_pct)
    w = a[start:start + W]
    rows = []
    wname = f"{cond}30hz{load_pct}_w{widx}"
    csv = os.path.join(scratch, "windows", wname + ".csv")
    if use_gs:
        os.makedirs(os.path.dirname(csv), exist_ok=True)
        write_csv(csv, w)
    for ch in bl_channels:
        c = CHANNELS.index(ch)
        y = w[:, c].astype(float)
        row = dict(cond=cond, label=int(cond == "b"), load=load_pct, window=widx, start=start, W=W, d=d,
                   P_in=P_in, channel=ch, sig_rms=float(np.std(y)), sig_kurt=kurt(y))
        # baselines on the whole window, monitored gear = the 32-tooth input pinion
        row["bl_fft_ser"] = fft_ser(y - y.mean(), P_in, 32)
        row["bl_tsa_fm4"] = tsa_fm4(y, P_in, 32)
        imf1 = gs_emd_imf1(csv, ch, P_in, os.path.join(scratch, "gs", wname, ch, "emd")) if use_gs else None
        row["emd_source"] = "gearscope" if imf1 is not None else "pyemd"
        if imf1 is None:
            imf1 = pyemd_imf1(y)
        row["bl_emd_kurt"] = emd_env_kurt(imf1, P_in / 32)
        if ch in mr_channels:
            t = time.time()
            os.makedirs(os.path.join(scratch, "r0"), exist_ok=True)
            cache = os.path.join(scratch, "r0", f"{wname}_{ch}_d{d}_L{MAX_LEVEL}.npz")
            if os.path.exists(cache):
                z = np.load(cache, allow_pickle=True)
                res = dict(r0=z["r0"], x0=z["x0"], levels=list(z["levels"]))
            else:
                res = first_bin_mrdmd(y, d, MAX_LEVEL)
                np.savez(cache, r0=res["r0"], x0=res["x0"], levels=np.array(res["levels"], dtype=object))
            row.update(py_seconds=time.time() - t,
                       rank0=res["levels"][0]["rank"], rank0_frac=res["levels"][0]["rank"] / (d + 1),
                       slow_total=sum(lv["slow"] for lv in res["levels"]),
                       ranks="/".join(str(lv["rank"]) for lv in res["levels"]),
                       slows="/".join(str(lv["slow"]) for lv in res["levels"]))
            row.update(residual_readings(res["r0"], res["x0"], P_in))
            np.save(os.path.join(scratch, "r0", f"{wname}_{ch}.npy"), res["r0"])
        rows.append(row)
    return rows


def gs_crosscheck(spec, jobs_by_name, scratch):
    """Run `gearscope detect --engine dense` on a few windows and compare with our r_0 / index."""
    out = []
    for item in spec:
        wname, ch = item.split(":")
        job = jobs_by_name[wname]
        (cond, load_pct, widx, start, W, d, P_in, *_rest) = job
        csv = os.path.join(scratch, "windows", wname + ".csv")
        write_csv(csv, load(cond, load_pct)[start:start + W])
        od = os.path.join(scratch, "gs", wname, ch, "detect")
        summ = os.path.join(od, "summary.json")
        if not os.path.exists(summ):
            rc, err, dt = run([GS, "detect", csv, "--column", ch, "--delay", str(d), "--max-level", str(MAX_LEVEL),
                               "--engine", "dense", "--no-figures", "--samples-per-rev", f"{P_in:.3f}",
                               "--teeth", "32", "--out", od])
            if rc != 0:
                out.append(dict(window=wname, channel=ch, error=" ".join(err)))
                continue
        s = json.load(open(summ))
        rg = np.load(os.path.join(od, "residual.npy"))
        r0 = np.load(os.path.join(scratch, "r0", f"{wname}_{ch}.npy"))
        e = np.abs(signal.hilbert(r0))
        out.append(dict(window=wname, channel=ch, gs_damage_index=s["damage_index"], py_kurt_e2=kurt(e ** 2),
                        r0_max_rel_diff=float(np.max(np.abs(rg - r0)) / np.max(np.abs(r0))),
                        gs_ranks=[lv["rank"] for lv in s["levels"]], gs_slow=[lv["slow_modes"] for lv in s["levels"]],
                        gs_mrdmd_seconds=s["run_time_seconds"]["mrdmd"], gs_events=len(s.get("events") or [])))
    return out


# ------------------------------------------------------------------ 4. statistics
def auc(h, b):
    h = np.asarray(h, float)
    b = np.asarray(b, float)
    h = h[np.isfinite(h)]
    b = b[np.isfinite(b)]
    if len(h) == 0 or len(b) == 0:
        return float("nan")
    gt = (b[:, None] > h[None, :]).sum()
    eq = (b[:, None] == h[None, :]).sum()
    return float((gt + 0.5 * eq) / (len(h) * len(b)))


def conformal_threshold(v, alpha=ALPHA):
    v = np.sort(np.asarray(v, float))
    n = len(v)
    k = math.ceil((n + 1) * (1 - alpha))
    return (v[k - 1] if k <= n else np.inf), n, k


def lolo(rows, key, direction="learned"):
    """Leave-one-load-out: direction from the training loads (or +1 a priori), threshold = conformal
    order statistic of the training healthy windows, FA on held-out healthy, DR on held-out broken."""
    per = []
    for L in sorted({r["load"] for r in rows}):
        tr = [r for r in rows if r["load"] != L and r.get(key) is not None and np.isfinite(r[key])]
        te = [r for r in rows if r["load"] == L and r.get(key) is not None and np.isfinite(r[key])]
        htr = [r[key] for r in tr if r["label"] == 0]
        btr = [r[key] for r in tr if r["label"] == 1]
        if direction == "learned":
            s = 1.0 if auc(htr, btr) >= 0.5 else -1.0
        else:
            s = 1.0
        thr, n, k = conformal_threshold([s * x for x in htr])
        hte = [s * r[key] for r in te if r["label"] == 0]
        bte = [s * r[key] for r in te if r["label"] == 1]
        fa = float(np.mean([x > thr for x in hte])) if hte else float("nan")
        dr = float(np.mean([x > thr for x in bte])) if bte else float("nan")
        per.append(dict(load=L, sign=s, thr=s * thr, n=n, k=k, fa=fa, dr=dr, n_h=len(hte), n_b=len(bte)))
    return per


def summarise(rows, keys, label):
    out = []
    for key in keys:
        vals = [r.get(key) for r in rows]
        if not any(isinstance(v, (int, float)) and v is not None and np.isfinite(v) for v in vals):
            continue
        h = [r[key] for r in rows if r["label"] == 0 and r.get(key) is not None]
        b = [r[key] for r in rows if r["label"] == 1 and r.get(key) is not None]
        a = auc(h, b)
        # per-load AUC (within each load) -> does it separate at every load?
        al = [auc([r[key] for r in rows if r["label"] == 0 and r["load"] == L],
                  [r[key] for r in rows if r["label"] == 1 and r["load"] == L]) for L in sorted({r["load"] for r in rows})]
        res = dict(group=label, reading=key, auc=a, auc_within_load_min=float(np.nanmin(al)) if al else float("nan"),
                   auc_within_load_max=float(np.nanmax(al)) if al else float("nan"))
        for direction in ("learned", "up"):
            per = lolo(rows, key, direction)
            fa = [p["fa"] for p in per]
            dr = [p["dr"] for p in per]
            res[f"{direction}_fa_median"] = float(np.nanmedian(fa))
            res[f"{direction}_fa_worst"] = float(np.nanmax(fa))
            res[f"{direction}_dr_median"] = float(np.nanmedian(dr))
            res[f"{direction}_dr_worst"] = float(np.nanmin(dr))
            res[f"{direction}_signs"] = "".join("+" if p["sign"] > 0 else "-" for p in per)
            res[f"{direction}_per_load"] = ";".join(f"{p['load']}:fa={p['fa']:.2f},dr={p['dr']:.2f}" for p in per)
        # Spearman correlation with load among healthy windows (load dependence)
        hh = [(r["load"], r[key]) for r in rows if r["label"] == 0 and r.get(key) is not None]
        res["healthy_spearman_vs_load"] = float(stats.spearmanr(*zip(*hh))[0]) if len(hh) > 3 else float("nan")
        out.append(res)
    return out


# ------------------------------------------------------------------ figures
def figures(rows, scratch, outdir, channel, load_pct, P_in_by_rec):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(3, 2, figsize=(15, 9))
    for j, cond in enumerate("hb"):
        wname = f"{cond}30hz{load_pct}_w0"
        r0 = np.load(os.path.join(scratch, "r0", f"{wname}_{channel}.npy"))
        P = P_in_by_rec[(cond, load_pct)]
        e = np.abs(signal.hilbert(r0))
        n = np.arange(len(r0))
        ax[0, j].plot(n / P, r0, lw=0.5)
        ax[0, j].set_title(f"{wname} {channel}: r_0 (d+1={len(r0)})")
        ax[1, j].plot(n / P, e ** 2, lw=0.5, color="C1")
        ax[1, j].set_title(f"squared envelope |H(r_0)|^2, kurt(e^2)={kurt(e**2):.2f}")
        for k in range(6):
            ax[0, j].axvline(k, color="k", lw=0.4)
            ax[1, j].axvline(k, color="k", lw=0.4)
        ax[1, j].set_xlabel("input-shaft revolutions")
        o = np.linspace(0.05, 6, 600)
        amp = [env_order_amp(e, P, oo) for oo in o]
        ax[2, j].plot(o, amp, lw=0.8)
        ax[2, j].set_xlabel("envelope order (input shaft = 1, slow shaft = 0.2)")
        ax[2, j].set_title("envelope spectrum (modulation depth)")
        for k in range(1, 7):
            ax[2, j].axvline(k, color="r", lw=0.3)
    fig.tight_layout()
    p = os.path.join(outdir, f"residual_{channel}_load{load_pct}.png")
    fig.savefig(p, dpi=80)
    plt.close(fig)
    return p


def scatter_fig(rows, outdir, keys, channel):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    keys = [k for k in keys if any(r.get(k) is not None for r in rows)]
    nc = 4
    nr = int(math.ceil(len(keys) / nc))
    fig, ax = plt.subplots(nr, nc, figsize=(4 * nc, 3 * nr), squeeze=False)
    rr = [r for r in rows if r["channel"] == channel]
    for i, k in enumerate(keys):
        a = ax[i // nc, i % nc]
        for lab, col in ((0, "C0"), (1, "C3")):
            xs = [r["load"] + (3 if lab else -3) for r in rr if r["label"] == lab and r.get(k) is not None]
            ys = [r[k] for r in rr if r["label"] == lab and r.get(k) is not None]
            a.plot(xs, ys, "o", ms=3, color=col, label="broken" if lab else "healthy")
        a.set_title(k, fontsize=9)
        a.set_xlabel("load %")
    ax[0, 0].legend(fontsize=7)
    fig.tight_layout()
    p = os.path.join(outdir, f"readings_vs_load_{channel}.png")
    fig.savefig(p, dpi=70)
    plt.close(fig)
    return p


# ------------------------------------------------------------------ main
def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="2 windows per recording, mrDMD on a4 only, no cross-check")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--mrdmd-channels", default="a4", help="channels whose mrDMD residual is computed")
    ap.add_argument("--baseline-channels", default="a1,a2,a3,a4")
    ap.add_argument("--gs-check", default="h30hz40_w0:a4,b30hz40_w0:a4",
                    help="windows:channel run through `gearscope detect --engine dense` as a cross-check ('' for none)")
    ap.add_argument("--no-gearscope", action="store_true")
    ap.add_argument("--out", default=None)
    ap.add_argument("--scratch", default=os.path.join(HERE, "scratch"))
    args = ap.parse_args()
    out = args.out or os.path.join(HERE, "results-quick" if args.quick else "results")
    os.makedirs(out, exist_ok=True)
    os.makedirs(os.path.join(args.scratch, "r0"), exist_ok=True)
    mr_channels = ["a4"] if args.quick else args.mrdmd_channels.split(",")
    bl_channels = sorted(set(args.baseline_channels.split(",")) | set(mr_channels))
    use_gs = (not args.no_gearscope) and gs_available()
    print(f"gearscope {'used' if use_gs else 'NOT used'}; mrDMD on {mr_channels}; baselines on {bl_channels}", flush=True)

    # 1. estimates per recording (all four channels, labels not used)
    est = {}
    for cond in "hb":
        for L in LOADS:
            e = estimate_rotation(load(cond, L))
            est[f"{cond}30hz{L}"] = e
            print(f"{cond}30hz{L}: mesh period {e['mesh_period']:.4f} samples, teeth {e['teeth']}, "
                  f"P_in {e['P_in']:.2f}, slow q {e['q_slow']} -> {e['T_slow']:.1f}", flush=True)
    with open(os.path.join(out, "estimates.json"), "w") as fh:
        json.dump(est, fh, indent=1, default=float)

    # 2. protocol: per recording P_in (blind estimate), slow revolution = 5 P_in (machine constant)
    jobs = []
    P_by = {}
    by_name = {}
    for cond in "hb":
        for L in LOADS:
            P_in = est[f"{cond}30hz{L}"]["P_in"]
            T = 5 * P_in
            d = int(round(SLOW_REVS_PER_DELAY * T))
            W = d + int(round(SNAPSHOT_SLOW_REVS * T))
            nwin = len(load(cond, L)) // W
            if args.quick:
                nwin = min(nwin, 2)
            P_by[(cond, L)] = P_in
            for k in range(nwin):
                j = (cond, L, k, k * W, W, d, P_in, mr_channels, bl_channels, use_gs, args.scratch)
                jobs.append(j)
                by_name[f"{cond}30hz{L}_w{k}"] = j
    protocol = dict(name="gfd-30hz", channel="a4", P_in="per recording: 32 / f_mesh (blind)",
                    delay="round(5 P_in)", window="delay + round(35 P_in)", hop="window", max_level=MAX_LEVEL,
                    samples_per_rev="P_in", teeth=32,
                    windows=[dict(name=n, start=j[3], W=j[4], d=j[5], P_in=j[6]) for n, j in by_name.items()])
    with open(os.path.join(out, "protocol.json"), "w") as fh:
        json.dump(protocol, fh, indent=1)
    print(f"{len(jobs)} windows", flush=True)
    rows = []
    t0 = time.time()
    with ProcessPoolExecutor(max_workers=args.jobs) as ex:
        for i, rr in enumerate(ex.map(process_window, jobs)):
            rows.extend(rr)
            print(f"[{i+1}/{len(jobs)}] {rr[0]['cond']}{rr[0]['load']} w{rr[0]['window']} "
                  f"({time.time()-t0:.0f}s)", flush=True)
    keys = sorted({k for r in rows for k in r})
    with open(os.path.join(out, "windows.csv"), "w") as fh:
        fh.write(",".join(keys) + "\n")
        for r in rows:
            fh.write(",".join("" if r.get(k) is None else str(r.get(k)) for k in keys) + "\n")

    # gearscope cross-check on a few windows (its damage index == kurt_e2 of our r_0?)
    if use_gs and args.gs_check and not args.quick:
        cc = gs_crosscheck([s for s in args.gs_check.split(",") if s], by_name, args.scratch)
        with open(os.path.join(out, "gearscope_crosscheck.json"), "w") as fh:
            json.dump(cc, fh, indent=1)
        print("gearscope cross-check:", json.dumps(cc), flush=True)

    readings = ["kurt_e2", "resid_rms_ratio", "resid_kurt", "resid_crest", "env_peak_median",
                "env_o02", "env_o04", "env_o1", "env_o3", "env_in123", "rank0", "rank0_frac", "slow_total",
                "resid_rms_abs", "sig_rms", "sig_kurt"]
    baselines = ["bl_fft_ser", "bl_tsa_fm4", "bl_emd_kurt"]
    table = []
    for ch in bl_channels:
        rr = [r for r in rows if r["channel"] == ch]
        table += summarise(rr, (readings if ch in mr_channels else ["sig_rms", "sig_kurt"]) + baselines, ch)
    tkeys = list(table[0].keys())
    with open(os.path.join(out, "auc_lolo.csv"), "w") as fh:
        fh.write(",".join(tkeys) + "\n")
        for t in table:
            fh.write(",".join(f'"{t[k]}"' if isinstance(t[k], str) else f"{t[k]:.4g}" for k in tkeys) + "\n")
    with open(os.path.join(out, "auc_lolo.md"), "w") as fh:
        fh.write("| ch | reading | AUC (b>h) | within-load AUC min..max | LOLO FA med/worst | LOLO DR med/worst | dir | a-priori-up FA med/worst | DR med/worst | healthy rho(load) |\n")
        fh.write("|---|---|---|---|---|---|---|---|---|---|\n")
        for t in table:
            fh.write(f"| {t['group']} | {t['reading']} | {t['auc']:.2f} | {t['auc_within_load_min']:.2f}..{t['auc_within_load_max']:.2f} | "
                     f"{t['learned_fa_median']:.2f}/{t['learned_fa_worst']:.2f} | {t['learned_dr_median']:.2f}/{t['learned_dr_worst']:.2f} | "
                     f"{t['learned_signs']} | {t['up_fa_median']:.2f}/{t['up_fa_worst']:.2f} | {t['up_dr_median']:.2f}/{t['up_dr_worst']:.2f} | "
                     f"{t['healthy_spearman_vs_load']:.2f} |\n")
    figdir = os.path.join(out, "figs")
    os.makedirs(figdir, exist_ok=True)
    for ch in mr_channels:
        figures(rows, args.scratch, figdir, ch, 40, P_by)
        scatter_fig(rows, figdir, readings + baselines, ch)
    subprocess.run([sys.executable, os.path.join(HERE, "spectra_fig.py"), figdir], cwd=HERE)
    print(open(os.path.join(out, "auc_lolo.md")).read())
    print(f"done in {time.time()-t0:.0f}s -> {out}")


if __name__ == "__main__":
    main()
