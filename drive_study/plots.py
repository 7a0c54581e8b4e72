"""The figures: Fig. 2 (the motor FMU's admittance), Fig. 3 (|NTF| of the designs), the currents of
a Table II cell, and the load step of the three-phase drive."""
import numpy as np

from .paper import DESIGNS, FREQUENCY, K_START, SLIPS, H
from .response import admittance_eq2, fmu_admittance, ntf_response
from .tables import reference_voltage
from .three_phase import STEP_LOADS, STEP_TIME, STRATEGIES, WINDOW, windowed_snr


def mpl():
    """matplotlib.pyplot on the Agg backend with the figures' style."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    plt.rcParams.update({"font.size": 11, "axes.grid": True, "grid.alpha": 0.35,
                         "axes.titlesize": 12, "legend.fontsize": 10})
    return plt


SLIP_COLORS = {0.043: "tab:blue", 0.2: "tab:orange", 0.6: "tab:green"}
DESIGN_STYLE = {"delsig": ("black", "-"), "motor_fir_0.043": ("tab:blue", "-"),
                "motor_fir_0.2": ("tab:orange", "--"), "motor_fir_0.6": ("tab:green", "-.")}


def fig2_admittance(path, motor_path):
    plt = mpl()
    f = np.logspace(0, np.log10(50e3), 600)
    fig, ax = plt.subplots(figsize=(8, 5))
    worst = 0.0
    for s in SLIPS:
        y_fmu, _ = fmu_admittance(motor_path, s, f)
        y_eq = admittance_eq2(f, s)
        worst = max(worst, float(np.max(np.abs(20 * np.log10(np.abs(y_fmu) / np.abs(y_eq))))))
        ax.semilogx(f, 20 * np.log10(np.abs(y_fmu)), color=SLIP_COLORS[s], lw=2.2,
                    label=f"σ = {s}  (FMU)")
        ax.semilogx(f[::25], 20 * np.log10(np.abs(y_eq[::25])), ls="none", marker="o", ms=5,
                    mfc="none", color="black", label="eq. (2), analytic (all σ)" if s == SLIPS[0] else None)
    ax.axvline(FREQUENCY, color="grey", ls=":", lw=1.2)
    ax.text(FREQUENCY * 1.08, -83.5, "50 Hz\ndrive", color="grey", va="bottom")
    ax.set_xlabel("frequency f [Hz]")
    ax.set_ylabel("|Y(j2πf)| [dB re 1 S]")
    ax.set_title("Fig. 2 — motor admittance Y(j2πf), phase a, at three slips\n"
                 "(lines: InductionMotor FMU, linearized mode; circles: eq. (2))", fontsize=11)
    ax.set_xlim(f[0], f[-1])
    ax.set_ylim(-85, -22)
    handles, labels = ax.get_legend_handles_labels()
    order = [k for k, name in enumerate(labels) if "eq. (2)" not in name] + \
            [k for k, name in enumerate(labels) if "eq. (2)" in name]
    ax.legend([handles[k] for k in order], [labels[k] for k in order], loc="lower left")
    fig.tight_layout()
    fig.savefig(path, dpi=130)
    plt.close(fig)
    return worst


def fig3_ntf(path, ntfs, fs=100e3, h_inf=1.5, osr=1000):
    plt = mpl()
    f = np.logspace(-1, np.log10(fs / 2), 1500)
    fig, ax = plt.subplots(figsize=(8, 5))
    for key, label, _ in DESIGNS:
        color, ls = DESIGN_STYLE[key]
        mag = 20 * np.log10(np.maximum(np.abs(ntf_response(ntfs[key], f, fs)), 1e-12))
        ax.semilogx(f, mag, color=color, ls=ls, lw=2, label=label)
    ax.axhline(20 * np.log10(h_inf), color="red", ls=":", lw=1.2)
    ax.text(0.15, 20 * np.log10(h_inf) + 2, f"H∞ = {h_inf} ({20 * np.log10(h_inf):.1f} dB)", color="red")
    ax.axvline(fs / (2 * osr), color="grey", ls=":", lw=1.2)
    ax.text(fs / (2 * osr) * 1.1, -80, f"signal band edge\nfs/(2·OSR) = {fs / (2 * osr):.0f} Hz",
            color="dimgrey")
    ax.set_ylim(-200, 15)
    ax.set_xlim(f[0], f[-1])
    ax.set_xlabel("frequency f [Hz]  (fs = 100 kHz)")
    ax.set_ylabel(r"$|\mathrm{NTF}(e^{\,j2\pi f/f_s})|$ [dB]")
    ax.set_title("Fig. 3 — conventional (DELSIG) NTF and motor-aware FIR NTFs\n"
                 "(b/a from the DeltaSigmaModulator FMU's `ntf` parameter)", fontsize=11)
    ax.legend(loc="center left", bbox_to_anchor=(0.0, 0.45))
    fig.tight_layout()
    fig.savefig(path, dpi=130)
    plt.close(fig)


def fig_currents(path, traces):
    plt = mpl()
    std, best = traces[(0, 0)], traces.get((3, 0))
    t = np.arange(len(std["i"])) * H
    w0 = (t >= 0.2) & (t < 0.26)
    fig = plt.figure(figsize=(10, 8))
    gs = fig.add_gridspec(3, 2, height_ratios=[1.25, 1, 1])
    ax = fig.add_subplot(gs[0, :])
    ax.plot(t[w0] * 1e3, std["i"][w0], color="tab:red", lw=0.8, label="i_a, motor fed by the ΔΣ modulator (DELSIG NTF)")
    ax.plot(t[w0] * 1e3, std["i_ref"][w0], color="black", lw=1.6, ls="--", label="i_a, ideal drive (v_a = v_ref)")
    ax.set_xlabel("time [ms]")
    ax.set_ylabel("current [A]")
    ax.set_title("Phase-a current (step-averaged, i_a_avg), linearized motor at σ = 0.043, "
                 "v_ref = 190 V · sin(2π·50 Hz·t)", fontsize=11)
    ax.set_ylim(-1.75, 2.3)
    ax.legend(loc="upper center", fontsize=9, ncol=2)
    # zoom window around the current's peak in the first period
    k_peak = np.argmax(np.where(w0 & (t < 0.22), std["i_ref"], -np.inf))
    tz0 = t[k_peak] - 1e-3
    wz = (t >= tz0) & (t < tz0 + 2e-3)
    ax.axvspan(t[wz][0] * 1e3, t[wz][-1] * 1e3, color="gold", alpha=0.35, lw=0)
    az = fig.add_subplot(gs[1, 0])
    az.plot(t[wz] * 1e3, std["i"][wz], color="tab:red", lw=1.0, label="with modulator (DELSIG)")
    az.plot(t[wz] * 1e3, std["i_ref"][wz], color="black", lw=1.6, ls="--", label="ideal")
    az.set_xlabel("time [ms]")
    az.set_ylabel("current [A]")
    az.set_title("zoom on the ripple (shaded span above), 2 ms", fontsize=11)
    lo, hi = az.get_ylim()
    az.set_ylim(lo, hi + 0.35 * (hi - lo))
    az.legend(loc="upper center", fontsize=9, ncol=2)
    av = fig.add_subplot(gs[1, 1])
    wv = (t >= tz0) & (t < tz0 + 0.2e-3)
    av.step(t[wv] * 1e3, std["v"][wv], where="post", color="tab:purple", lw=1.0, label="v_out (modulator)")
    av.plot(t[wv] * 1e3, [reference_voltage(k) for k in np.nonzero(wv)[0]], color="black", lw=1.6,
            ls="--", label="v_ref")
    av.set_xlabel("time [ms]")
    av.set_ylabel("voltage [V]")
    av.set_ylim(-400, 620)
    av.set_yticks([-320, -160, 0, 160, 320])
    av.set_title("leg voltage, first 0.2 ms of the zoom (20 ticks)", fontsize=11)
    av.legend(loc="upper center", fontsize=9, ncol=2)
    ae = fig.add_subplot(gs[2, :])
    rms = lambda tr: 1e3 * float(np.sqrt(np.mean((tr["i"] - tr["i_ref"])[K_START:] ** 2)))
    ae.plot(t[w0] * 1e3, (std["i"] - std["i_ref"])[w0] * 1e3, color="tab:red", lw=0.6,
            label=f"DELSIG NTF (rms {rms(std):.1f} mA over 0.2–1.2 s)")
    if best is not None:
        ae.plot(t[w0] * 1e3, (best["i"] - best["i_ref"])[w0] * 1e3, color="tab:green", lw=0.6,
                alpha=0.85, label=f"FIR NTF optimized for σ=0.6 (rms {rms(best):.1f} mA)")
    lo, hi = ae.get_ylim()
    ae.set_ylim(lo, hi + 0.4 * (hi - lo))
    ae.set_xlabel("time [ms]")
    ae.set_ylabel("i − i_ideal [mA]")
    ae.set_title("current error i − i_ideal (the noise of Table II) at σ = 0.043", fontsize=11)
    ae.legend(loc="upper right", fontsize=9, ncol=2)
    fig.tight_layout()
    fig.savefig(path, dpi=130)
    plt.close(fig)


def fig_load_step(path, r):
    plt = mpl()
    ref = r["step_reference"]
    fig, ax = plt.subplots(3, 1, figsize=(9, 9), sharex=True)
    t = np.arange(len(ref["slip"])) * H
    dec = slice(None, None, 100)
    ax[0].plot(t[dec], ref["slip"][dec], "k--", label="reference motor (ideal supply)")
    for key, label, _, _ in STRATEGIES:
        run = r["load_step"][key]
        ax[0].plot(t[dec], run["slip"][dec], label=label)
        w = windowed_snr(run, ref)
        ax[1].plot([x for x, _ in w], [y for _, y in w], marker=".", label=label)
        ax[2].plot(t[dec], run["design_slip"][dec], label=label)
    ax[0].set_ylabel("slip")
    ax[1].set_ylabel(f"SNR of i_a_avg, {WINDOW:g} s windows (dB)")
    ax[2].set_ylabel("design_slip in force")
    ax[2].set_xlabel("t (s)")
    for a in ax:
        a.axvline(STEP_TIME, color="gray", lw=0.8)
        a.grid(alpha=0.3)
    ax[0].legend(fontsize=7)
    fig.suptitle(f"Load step {STEP_LOADS[0]} → {STEP_LOADS[1]} N·m at t = {STEP_TIME} s (three-phase, 192 V, 50 Hz)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def fig_pwm_vs_dsm(path, r):
    """SNR of the phase current against the switching rate, one curve per family, per load."""
    from .pwm import DSM_ROWS, PWM_ROWS, cells
    from .three_phase import LOADS
    plt = mpl()
    fig, axes = plt.subplots(1, len(LOADS), figsize=(14, 4.6), sharey=True)
    styles = {"delsig": ("black", "o-"), "motor_fir_0.2_bz": ("tab:green", "s-"),
              "pwm_natural": ("tab:red", "^--"), "pwm_regular_symmetric": ("tab:purple", "v--")}
    for ax, load in zip(axes, LOADS):
        for key, lab, _ in DSM_ROWS + PWM_ROWS:
            pts = sorted((r["table4"][(key, rate, load)]["switching_rate"] / 1e3, r["table4"][(key, rate, load)]["snr_db"])
                         for _, k, rate in cells() if k == key)
            color, style = styles[key]
            ax.plot(*zip(*pts), style, color=color, label=lab, ms=5)
        ax.set_xscale("log")
        ax.set_xlabel("switching rate of a leg [kHz]")
        ax.set_title(f"Λ = {load} N·m")
    axes[0].set_ylabel("SNR of i_a [dB]")
    axes[0].legend(fontsize=8, loc="lower right")
    fig.suptitle("ΔΣ against PWM: three-phase nonlinear drive, 192 V, 50 Hz (reference motor on the ideal supply)")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def fig_spectra(path, r):
    """Spectra of the current error of the cells in pwm.SPECTRA (≈ 60 kHz switching each)."""
    from .pwm import SPECTRA, SPECTRUM_LOAD, label
    plt = mpl()
    fig, ax = plt.subplots(figsize=(10, 5))
    for (key, rate), color in zip(SPECTRA, ("tab:red", "black", "tab:green")):
        c = r["table4"][(key, rate, SPECTRUM_LOAD)]
        freq, spec = c["spectrum"]
        keep = freq > 0
        ax.semilogx(freq[keep], 20 * np.log10(np.maximum(spec[keep], 1e-12)), color=color, lw=0.7, alpha=0.85,
                    label=f"{label(key)}, {rate / 1e3:g} kHz ({c['switching_rate'] / 1e3:.1f} kHz switching; "
                          f"largest line above 100 Hz {c['spectral_peak_db']:.1f} dB)")
    ax.set_xlabel("frequency [Hz]")
    ax.set_ylabel("current error, dB re the fundamental of i_a")
    ax.set_ylim(-160, 0)
    ax.set_title(f"Spectrum of the phase-a current error (Hann window over [0.2, 0.7) s), Λ = {SPECTRUM_LOAD} N·m")
    ax.legend(fontsize=8, loc="upper left")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


#: Table V's figure: (color, line style, marker) per design; the regular-sampling PWM rows are left out
VECTOR_STYLE = {"vector_o1": ("tab:blue", "-", "o"), "vector_o1_h15": ("deepskyblue", "-", "h"),
                "vector_o1_pen": ("tab:cyan", "-", "s"), "vector_o1_pen_la4": ("navy", "-", "D"),
                "vector_o2": ("tab:purple", "-", "^"), "vector_o3": ("tab:pink", "-", "v"),
                "vector_o4": ("tab:brown", "-", "<"), "vector_motor_fir": ("tab:green", "-", ">"),
                "delsig": ("black", "--", "o"), "motor_fir_0.2_bz": ("grey", "--", "s"),
                "pwm_natural": ("tab:red", ":", "x"), "pwm_natural_svpwm": ("tab:orange", ":", "*"),
                "pwm_natural_dpwm1": ("gold", ":", "+")}


def fig_vector_dsm(path, r):
    """Table V: SNR and common mode against the switching rate (M = 0.6, Λ = 1.366 N·m), SNR
    against M at 60 kHz, and the current-error spectra of table5.SPECTRUM_ROWS."""
    from . import table5 as t5
    plt = mpl()
    fig, ax = plt.subplots(2, 2, figsize=(14, 10))
    keys = [k for k in VECTOR_STYLE if k in r["keys"]]
    for k in keys:
        color, ls, mk = VECTOR_STYLE[k]
        pts = sorted((c["switching_rate"] / 1e3, c["snr_db"], c["cm_rms_v"]) for (kk, _, load, m), c in r["cells"].items()
                     if kk == k and load == t5.SPECTRUM_LOAD and m == t5.M_TABLE)
        x = [p[0] for p in pts]
        ax[0, 0].plot(x, [p[1] for p in pts], ls=ls, marker=mk, color=color, ms=5, label=t5.label(k))
        ax[0, 1].plot(x, [p[2] for p in pts], ls=ls, marker=mk, color=color, ms=5, label=t5.label(k))
        sw = [(m, r["sweep"].get((k, m))) for m in t5.M_SWEEP]
        sw = [(m, c["snr_db"]) for m, c in sw if c]
        if sw:
            ax[1, 0].plot(*zip(*sw), ls=ls, marker=mk, color=color, ms=6, label=t5.label(k))
    for a in (ax[0, 0], ax[0, 1]):
        a.set_xscale("log")
        a.set_xlabel("switching rate per leg [kHz]")
        for x in t5.TARGET_RATES:
            a.axvline(x / 1e3, color="grey", lw=0.6, ls=":")
    ax[0, 0].set_ylabel("SNR of i_a [dB]")
    ax[0, 0].set_title(f"SNR, M = {t5.M_TABLE:g}, Λ = {t5.SPECTRUM_LOAD} N·m (every measured cell)")
    ax[0, 1].legend(*ax[0, 0].get_legend_handles_labels(), fontsize=7, ncol=2, loc="center")   # the common mode's empty band
    ax[0, 1].set_ylabel("common-mode voltage [V rms]")
    ax[0, 1].set_title("common mode (v_a + v_b + v_c)/3 of the legs")
    ax[1, 0].set_xlabel("modulation index M (of the 320 V rail)")
    ax[1, 0].set_ylabel("SNR of i_a [dB]")
    ax[1, 0].set_title(f"SNR at ≈ {t5.SWEEP_RATE / 1e3:g} kHz per leg, Λ = {t5.SWEEP_LOAD:g} N·m")
    ax[1, 0].axvline(2 / np.sqrt(3), color="grey", lw=0.8, ls=":")
    ax[1, 0].axvline(1.0, color="grey", lw=0.8, ls=":")
    spectra = [(key[0], c) for key, c in r["cells"].items() if "spectrum" in c]
    for k, c in sorted(spectra, key=lambda kc: t5.SPECTRUM_ROWS.index(kc[0]) if kc[0] in t5.SPECTRUM_ROWS else 99):
        color, ls, _ = VECTOR_STYLE.get(k, ("k", "-", "o"))
        f, mag = c["spectrum"]
        ax[1, 1].semilogx(f, 20 * np.log10(np.maximum(mag, 1e-12)), color=color, lw=0.8,
                          label=f"{t5.label(k)}, {c['switching_rate'] / 1e3:.1f} kHz (largest line {c['spectral_peak_db']:.1f} dB)")
    ax[1, 1].set_xlabel("frequency [Hz]")
    ax[1, 1].set_ylabel("current error, dB re the fundamental")
    ax[1, 1].set_ylim(-140, 0)
    ax[1, 1].set_title(f"current-error spectrum (largest line per band), M = {t5.M_TABLE:g}, Λ = {t5.SPECTRUM_LOAD} N·m")
    ax[1, 1].legend(fontsize=7, loc="upper left")
    fig.suptitle(f"Table V — vector ΔΣ, per-leg ΔΣ and carrier PWM on one {t5.GRID * 1e6:g} µs current grid "
                 "(three-phase nonlinear drive, 50 Hz)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
