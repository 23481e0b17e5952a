//! The classical baselines of the report and their figures 9–13 (paper
//! §4.1, figures 9–13): the FFT amplitude spectrum with the mesh harmonics
//! and the sideband energy ratio of the summary table, the time-synchronous
//! average over the mesh period (amplitude, phase, residual envelope), and
//! the EMD with the Hilbert amplitude of IMF 1.
//!
//! What it may touch: the figure files `fig09_…`–`fig13_…` in the output
//! directory; it computes the baselines of the simulated signals with
//! [`sigproc`] and fits no mrDMD.

use std::path::Path;

use anyhow::{anyhow, Context};

use super::criterion::crack_lines;
use super::{fsec, Scenario};
use crate::commands::baseline::DEFAULT_MESH_PERIOD;
use crate::plot::{Figure, Panel, Rgb, XUnit};
use crate::report::FigureSection;

/// Revolution orders of the sidebands used by the FFT sideband energy ratio.
const SIDEBAND_ORDERS: usize = 3;

/// Baseline results of one scenario.
pub(super) struct Baselines {
    pub(super) freq: Vec<f64>,
    pub(super) spectrum: Vec<f64>,
    pub(super) harmonics: Vec<(usize, f64, f64)>,
    pub(super) ser: f64,
    pub(super) tsa_x: Vec<f64>,
    pub(super) tsa_amp: Vec<f64>,
    pub(super) tsa_phase: Vec<f64>,
    pub(super) tsa_res_angle: Vec<f64>,
    pub(super) tsa_res_env: Vec<f64>,
    pub(super) imfs: Vec<Vec<f64>>,
    pub(super) imf1_env: Vec<f64>,
}

/// Sideband energy ratio of a spectrum: sidebands `h f_mesh ± k f_rev`
/// (`k = 1..=3`, maximum within ±1 bin) over the harmonics' amplitudes.
fn sideband_ratio(spec: &sigproc::Spectrum, harmonics: &[sigproc::Harmonic], f_rev: f64) -> f64 {
    let res = spec.resolution();
    let n = spec.value.len();
    let at = |f: f64| -> f64 {
        let b = (f / res).round();
        if b < 1.0 || b as usize + 1 >= n {
            return 0.0;
        }
        let b = b as usize;
        spec.value[b - 1].max(spec.value[b]).max(spec.value[b + 1])
    };
    let (mut side, mut main) = (0.0, 0.0);
    for h in harmonics {
        main += h.value;
        for k in 1..=SIDEBAND_ORDERS {
            side += at(h.frequency - k as f64 * f_rev) + at(h.frequency + k as f64 * f_rev);
        }
    }
    if main > 0.0 {
        side / main
    } else {
        f64::NAN
    }
}

/// FFT with the mesh harmonics and their sideband ratio, TSA over the mesh
/// period with its residual envelope, and EMD with the IMF-1 envelope of one
/// scenario's whole signal.
pub(super) fn run_baselines(s: &Scenario) -> anyhow::Result<Baselines> {
    let mesh_period = DEFAULT_MESH_PERIOD;
    let fmesh = 1.0 / mesh_period;
    let f_rev = fmesh / gearsim::model::TEETH as f64;
    let dt = gearsim::model::OUTPUT_STEP;
    let spec = sigproc::amplitude_spectrum(&s.acc).context("computing the spectrum")?;
    let marks =
        sigproc::mark_harmonics(&spec, fmesh, 5, 2).context("marking the mesh harmonics")?;
    let ser = sideband_ratio(&spec, &marks, f_rev);
    let freq: Vec<f64> = spec.frequency.iter().map(|f| f / dt).collect();
    let harmonics = marks
        .iter()
        .map(|m| (m.order, m.frequency / dt, m.value))
        .collect();

    let r = sigproc::tsa(&s.acc, &sigproc::Period::Samples(mesh_period))
        .context("time-synchronous averaging")?;
    let feats =
        sigproc::hilbert_features(&r.average, 1.0).context("Hilbert transform of the TSA")?;
    let b0 = r.boundaries[0];
    let seg = r.boundaries[1] - r.boundaries[0];
    let npts = r.len();
    let tsa_x: Vec<f64> = (0..npts)
        .map(|j| {
            let t = b0 + j as f64 * seg / npts as f64;
            let i = (t.floor() as usize).min(s.angle.len() - 2);
            s.angle[i] + (s.angle[i + 1] - s.angle[i]) * (t - i as f64)
        })
        .collect();
    let (first, residual) =
        sigproc::tsa_residual(&s.acc, &r).context("computing the TSA residual")?;
    let z = sigproc::analytic_signal(&residual)?;
    let tsa_res_env = sigproc::instantaneous_amplitude(&z);
    let tsa_res_angle = s.angle[first..first + residual.len()].to_vec();

    let d = sigproc::emd(&s.acc, &sigproc::EmdConfig::default())
        .context("empirical mode decomposition")?;
    let imf1 = d
        .imfs
        .first()
        .ok_or_else(|| anyhow!("EMD of {} returned no IMF", s.name))?;
    let zi = sigproc::analytic_signal(imf1)?;
    let imf1_env = sigproc::instantaneous_amplitude(&zi);
    Ok(Baselines {
        freq,
        spectrum: spec.value.clone(),
        harmonics,
        ser,
        tsa_x,
        tsa_amp: feats.amplitude,
        tsa_phase: feats.phase,
        tsa_res_angle,
        tsa_res_env,
        imfs: d.imfs.iter().take(4).cloned().collect(),
        imf1_env,
    })
}

/// Figures 9–13 from the scenarios and their baselines (same order).
pub(super) fn figures(
    out: &Path,
    scen: &[Scenario],
    base: &[Baselines],
) -> anyhow::Result<Vec<FigureSection>> {
    let mut figs: Vec<FigureSection> = Vec::new();
    // Fig 9: spectra.
    {
        let mut fig = Figure::new().title("FFT amplitude spectra (mesh harmonics marked)");
        let fmax = 6.0 / DEFAULT_MESH_PERIOD / gearsim::model::OUTPUT_STEP;
        for (k, s) in scen.iter().enumerate() {
            let b = &base[k];
            let nz = b.freq.partition_point(|&f| f <= fmax).max(2);
            let mut p = Panel::new(s.name)
                .x_label("frequency [cycles per time unit]")
                .y_label("amplitude")
                .log_y(true)
                .line_color(
                    b.freq[..nz].to_vec(),
                    b.spectrum[..nz].iter().map(|v| v.max(1e-12)).collect(),
                    "",
                    Rgb::BLUE,
                );
            for &(o, f, _) in &b.harmonics {
                p = p.vline(
                    f,
                    if o == 1 {
                        "Ω_mesh".to_string()
                    } else {
                        format!("{o}Ω")
                    },
                    Rgb::RED,
                );
            }
            fig = fig.panel(p);
        }
        fig.size(1200, 240).save(out, "fig09_spectra")?;
        figs.push(fsec("fig9", "Figure 9: spectra", "The one-sided amplitude spectra of the six signals up to six times the mesh frequency, the mesh frequency and its harmonics marked in red. The crack adds weak sidebands at multiples of the revolution frequency (1/16 of the mesh frequency) around the harmonics; the summary table gives their measured energy ratio.".into(), "fig09_spectra"));
    }
    // Figs 10-11: TSA amplitude and phase.
    for (stem, id, what) in [
        ("fig10_tsa_amplitude", "fig10", "amplitude"),
        ("fig11_tsa_phase", "fig11", "phase"),
    ] {
        let mut fig =
            Figure::new().title(format!("TSA over the mesh period: instantaneous {what}"));
        for (k, s) in scen.iter().enumerate() {
            let b = &base[k];
            let y = if what == "amplitude" {
                b.tsa_amp.clone()
            } else {
                b.tsa_phase.clone()
            };
            fig = fig.panel(
                Panel::new(s.name)
                    .x_unit(XUnit::Degrees)
                    .y_label(if what == "amplitude" {
                        "|H|"
                    } else {
                        "phase [rad]"
                    })
                    .line_color(b.tsa_x.clone(), y, "", Rgb::palette(k)),
            );
        }
        fig.size(1200, 200).save(out, stem)?;
        figs.push(fsec(id, &format!("Figure {}: TSA {what}", &id[3..]), format!("The Hilbert {what} of the time-synchronous average over one mesh period (4π time units, 837.76 samples; the paper's T_r = 2 contradicts its own model) for the six scenarios. Averaging over all mesh periods spreads the once-per-revolution crack over the whole average, so healthy and cracked averages look alike."), stem));
    }
    // Figs 12-13: IMFs and IMF-1 envelope.
    {
        let s = &scen[1];
        let b = &base[1];
        let mut fig = Figure::new()
            .title("EMD of steady-cracked: first IMFs")
            .size(1200, 180);
        for (i, imf) in b.imfs.iter().enumerate() {
            fig = fig.panel(crack_lines(
                Panel::new(format!("IMF {}", i + 1))
                    .x_unit(XUnit::Degrees)
                    .line_color(s.angle.clone(), imf.clone(), "", Rgb::palette(i)),
                s.angle[0],
                s.angle[s.angle.len() - 1],
            ));
        }
        fig.save(out, "fig12_imfs")?;
        figs.push(fsec("fig12", "Figure 12: IMFs", "The first intrinsic mode functions of the EMD (PyEMD defaults) of the steady-load cracked signal, crack angles marked. IMF 1 holds the fastest oscillations, where a short stiffness drop would show first.".into(), "fig12_imfs"));
        let mut fig = Figure::new()
            .title("Instantaneous amplitude of IMF 1")
            .size(1200, 200);
        for (k, s) in scen.iter().enumerate() {
            fig = fig.panel(crack_lines(
                Panel::new(s.name)
                    .x_unit(XUnit::Degrees)
                    .y_label("|H(IMF 1)|")
                    .line_color(
                        s.angle.clone(),
                        base[k].imf1_env.clone(),
                        "",
                        Rgb::palette(k),
                    ),
                s.angle[0],
                s.angle[s.angle.len() - 1],
            ));
        }
        fig.save(out, "fig13_imf1_envelope")?;
        figs.push(fsec("fig13", "Figure 13: IMF-1 envelope", "The Hilbert amplitude of IMF 1 for the six scenarios, crack angles marked in red. The summary table gives the measured ratio of its largest value near the crack angles to its largest value elsewhere; that criterion looks for bursts, so where the crack shows as a dip of the IMF-1 envelope (mode mixing: the crack transient moves to another IMF) it does not count as standing out.".into(), "fig13_imf1_envelope"));
    }
    Ok(figs)
}
