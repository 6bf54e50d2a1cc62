"""Strut identification from a rig log: H1 frequency response, parameter fit, theory, Bode plot."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from cosim.review import analysis
from cosim.errors import CosimError, shown
from cosim.logs import read


def theory(model: str, params: dict, f_hz) -> np.ndarray | None:
    """Dynamic stiffness G(jω) = F/x [N/m] of a cosim strut FMU from its logged parameters."""
    from cosim.fmu_sources.cosim_kernel import circuit as cc
    from cosim.fmu_sources.cosim_kernel import network as net

    w = 2 * np.pi * np.asarray(f_hz, dtype=float)
    if model == "CosimStrut":  # the log holds every parameter value the run used
        if params.get("mode", "passive") != "passive":
            return None
        values = {n: float(v) for n, v in params.items() if n[0] in "kcb" and n[1:] in ("", "2", "3")}
        return net.frequency_response(net.parse(params["network"]), values, w)
    if model == "CosimMechatronic":  # 002 eq. 1 in the layouts of its Fig. 3 (linear model)
        p = params
        if p.get("nonlinear"):
            return None
        c = cc.parse(p["circuit1"], float(p["R_a"]), float(p["L_a"]))
        y_e = c.admittance(w) if c.n else np.full(len(w), c.D, dtype=complex)
        s = 1j * w
        Y = p["b_m"] * s + p["c_m"] + p["K_m"] * y_e
        b, cd = p["b"] * s, p["c"]
        per_v = {"MS1": b + cd + Y, "MS2": b + cd * Y / (cd + Y), "MS3": cd + b * Y / (b + Y),
                 "MS4": (b + cd) * Y / (b + cd + Y)}[p["layout"]]
        return p["k"] + s * per_v
    return None


def given_admittance(text: str, f_hz) -> np.ndarray:
    """G(jω) of a k/c/b network given as ``EXPR; NAME=VALUE, …`` (e.g. ``k || c || b; k=3e4, c=2e3, b=115``),
    or of an admittance Y(s) = F/v given as ``tf: N / D`` (coefficients of s, highest power first): G = jω·Y."""
    from cosim.fmu_sources.cosim_kernel import network as net

    if text.startswith("tf:"):
        from cosim.synthesis import parse_rational

        try:
            Y = parse_rational(text[3:])
        except ValueError as e:
            raise CosimError(f"--admittance {text!r}: {e}") from None
        s = 2j * np.pi * np.asarray(f_hz, dtype=float)
        return s * Y(s)
    expr, _, vals = text.partition(";")
    values = {n: 0.0 for n in ("k", "k2", "k3", "c", "c2", "c3", "b", "b2", "b3")}
    try:
        tree = net.parse(expr)
        for item in filter(None, (v.strip() for v in vals.split(","))):
            name, _, value = item.partition("=")
            values[name.strip()] = float(value)
        missing = [n for n in net.elements(tree) if n not in values]
        if missing:
            raise net.NetworkError(f"no value for {', '.join(missing)}")
    except (net.NetworkError, ValueError) as e:
        raise CosimError(f"--admittance {text!r}: {e}") from None
    return net.frequency_response(tree, values, 2 * np.pi * np.asarray(f_hz, dtype=float))


def measured(path, displacement: str = "rig.x", force: str = "rig.load_cell", band: tuple | None = None,
             segment: float | None = None) -> tuple[np.ndarray, np.ndarray, tuple, dict]:
    """F/x [N/m] measured on a rig log at the frequencies [Hz] where the drive has content, within
    ``band`` (default: the rig's chirp or sine band); returns (f, H, band, the log's cosim metadata)."""
    data = read(path, signals=[displacement, force])
    for s in (displacement, force):
        if s not in data.signals:
            raise CosimError(f"{path}: no signal {s!r} (use --displacement/--force)")
    t, x, F = data.time, data[displacement], data[force]
    meta = data.metadata.get("cosim", {})
    params = json.loads(meta.get("parameters", "{}"))
    rig = params.get(displacement.split(".")[0], {})
    if rig.get("profile") == "sine" and band is None:
        # steady sine: amplitude and phase at the drive frequency over the record's second half
        f0 = float(rig.get("frequency", 2.0))
        late = t >= t[0] + 0.5 * (t[-1] - t[0])
        basis = np.column_stack([np.sin(2 * np.pi * f0 * t[late]), np.cos(2 * np.pi * f0 * t[late])])
        cx = np.linalg.lstsq(basis, x[late], rcond=None)[0]
        cf = np.linalg.lstsq(basis, F[late], rcond=None)[0]
        return np.array([f0]), np.array([(cf[0] + 1j * cf[1]) / (cx[0] + 1j * cx[1])]), (f0, f0), meta
    if segment is not None and not 16 * np.median(np.diff(t)) <= segment <= t[-1] - t[0]:
        raise CosimError(f"--segment {segment:g}: expected from 16 samples ({16 * np.median(np.diff(t)):g} s) to "
                         f"the record's {t[-1] - t[0]:g} s")
    f, H, _ = analysis.frf_h1(t, x, F, segment)
    if band is None:
        prof = rig.get("profile", "chirp")
        if prof == "chirp":
            band = (float(rig.get("f0", 0.5)), float(rig.get("f1", 15.0)))
        elif prof == "sine":
            band = (0.5 * float(rig.get("frequency", 2.0)), 1.5 * float(rig.get("frequency", 2.0)))
        else:
            band = (float(f[1]), float(f[-1]) / 10)
    sxx = np.abs(np.fft.rfft(x - x.mean())) ** 2 if segment is None else None  # where x has energy
    keep = (f >= band[0]) & (f <= band[1]) & (f > 0)
    if sxx is not None and len(sxx) == len(f):
        keep &= sxx > 1e-6 * sxx[keep].max() if keep.any() else keep
    if not keep.any():
        raise CosimError(f"{path}: no frequency of the response lies in {band[0]:g}–{band[1]:g} Hz")
    return f[keep], H[keep], band, meta


def identify(path, displacement: str = "rig.x", force: str = "rig.load_cell", strut: str = "strut",
             fit: str = "kcb", band: tuple | None = None, segment: float | None = None, plot=None,
             admittance: str | None = None) -> dict:
    """H1 estimate of F/x from a rig log, a k/c/b fit and the strut's own admittance."""
    inputs = [(path, "the log read")]
    if plot:  # refused before the work, like every output
        from cosim.files import check_target

        if Path(plot).suffix.lower() not in (".png", ".svg"):
            raise CosimError(f"--plot {plot}: the plot file must end in .png or .svg")
        check_target(plot, inputs, "plot", "--plot")
    fk, Hk, band, meta = measured(path, displacement, force, band, segment)
    params = json.loads(meta.get("parameters", "{}"))
    fmus = json.loads(meta.get("fmus", "{}"))
    out = {"log": str(path), "displacement": displacement, "force": force, "band_hz": list(band),
           "frequencies": len(fk)}
    if fit == "kcb" and len(fk) >= 3:
        k, c, b = analysis.fit_parallel_kcb(fk, Hk)
        out["fit"] = {"k": k, "c": c, "b": b}
    model = fmus.get(strut, {}).get("model")
    if admittance:
        model = f"given: {admittance}"
        with np.errstate(all="ignore"):
            G = given_admittance(admittance, fk)
        bad = ~np.isfinite(G) | (G == 0)
        if bad.any():
            raise CosimError(f"--admittance {shown(admittance, 60)}: its value at {fk[bad][0]:.4g} Hz is "
                             f"{complex(G[bad][0])}; expected a finite, nonzero admittance")
    else:
        G = theory(model, params.get(strut, {}), fk) if model else None
    if G is not None:
        out["theory"] = {"model": model,
                         "max_magnitude_error_pct": float(100 * np.max(np.abs(np.abs(Hk) / np.abs(G) - 1))),
                         "max_phase_error_deg": float(np.max(np.abs(np.degrees(np.angle(Hk / G)))))}
    pick = np.unique(np.linspace(0, len(fk) - 1, min(len(fk), 8)).round().astype(int))
    out["table"] = [{"f_hz": float(fk[i]), "magnitude": float(abs(Hk[i])), "phase_deg": float(np.degrees(np.angle(Hk[i]))),
                     **({"theory_magnitude": float(abs(G[i])), "theory_phase_deg": float(np.degrees(np.angle(G[i])))}
                        if G is not None else {})} for i in pick]
    if plot:
        out["plot"] = str(bode_plot(plot, fk, Hk, G, out.get("fit"), Path(path).name, inputs))
    return out


def bode_plot(path, f, H, G=None, fit=None, title="", inputs=()):
    """Magnitude [N/m] and phase [°] of the measured response, the theory and the fit, to PNG/SVG."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax1, ax2) = plt.subplots(2, 1, sharex=True, figsize=(7, 6))
    ax1.loglog(f, np.abs(H), ".", ms=3, label="measured (H1)")
    ax2.semilogx(f, np.degrees(np.angle(H)), ".", ms=3, label="measured (H1)")
    if G is not None:
        ax1.loglog(f, np.abs(G), "-", label="strut model")
        ax2.semilogx(f, np.degrees(np.angle(G)), "-", label="strut model")
    if fit:
        w = 2 * np.pi * f
        Gf = fit["k"] - fit["b"] * w * w + 1j * fit["c"] * w
        label = f"fit k={fit['k']:.4g} N/m, c={fit['c']:.4g} Ns/m, b={fit['b']:.4g} kg"
        ax1.loglog(f, np.abs(Gf), "--", label=label)
        ax2.semilogx(f, np.degrees(np.angle(Gf)), "--", label=label)
    ax1.set_ylabel("|F/x| [N/m]")
    ax2.set_ylabel("phase [°]")
    ax2.set_xlabel("frequency [Hz]")
    ax1.set_title(f"strut frequency response {title}")
    for ax in (ax1, ax2):
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8)
    fig.tight_layout()
    from cosim.review.plot import save

    return save(fig, path, inputs)


def format_table(res: dict) -> str:
    lines = [f"{res['log']}: F/x from {res['force']} over {res['displacement']}, "
             f"{res['band_hz'][0]:g}–{res['band_hz'][1]:g} Hz ({res['frequencies']} frequencies)"]
    if "fit" in res:
        ft = res["fit"]
        lines += ["fit of a parallel spring-damper-inerter:",
                  f"  k = {ft['k']:.6g} N/m", f"  c = {ft['c']:.6g} N·s/m", f"  b = {ft['b']:.6g} kg"]
    if "theory" in res:
        th = res["theory"]
        lines.append(f"against the strut's admittance ({th['model']}): magnitude within "
                     f"{th['max_magnitude_error_pct']:.3g} %, phase within {th['max_phase_error_deg']:.3g}°")
    head = f"{'f [Hz]':>9s} {'|F/x| [N/m]':>13s} {'phase [°]':>10s}"
    if res["table"] and "theory_magnitude" in res["table"][0]:
        head += f" {'model |G|':>13s} {'model [°]':>10s}"
    lines.append(head)
    for r in res["table"]:
        row = f"{r['f_hz']:9.3f} {r['magnitude']:13.6g} {r['phase_deg']:10.3f}"
        if "theory_magnitude" in r:
            row += f" {r['theory_magnitude']:13.6g} {r['theory_phase_deg']:10.3f}"
        lines.append(row)
    if "plot" in res:
        lines.append(f"Bode plot: {res['plot']}")
    return "\n".join(lines)
