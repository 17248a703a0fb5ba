//! Self-contained HTML reports: one page, read top to bottom, figures inlined as SVG.

use std::fmt::Write as _;
use std::path::Path;

use anyhow::{Context, Result};
use geoswim_datadriven::diagnose::report::{
    DiagnosisReport, ParameterEstimate, Parameters, ReplanReport, SeparatingGait,
};
use serde_json::Value;

use crate::html::esc;

fn num(v: &Value) -> String {
    match v.as_f64() {
        Some(x) if x.is_finite() && x.fract() == 0.0 && x.abs() < 1e9 => format!("{x:.0}"),
        Some(x) if x.is_finite() && (x.abs() >= 1e4 || (x != 0.0 && x.abs() < 1e-3)) => {
            format!("{x:.3e}")
        }
        Some(x) if x.is_finite() => format!("{x:.4}"),
        Some(_) => "–".into(),
        None => esc(&v.to_string()),
    }
}

/// [`num`] of a number (non-finite: "–"; as in the JSON, where it is null).
fn numf(x: f64) -> String {
    num(&Value::from(x))
}

fn triple(v: &[f64]) -> String {
    v.iter().map(|x| numf(*x)).collect::<Vec<_>>().join(", ")
}

/// The smallest and largest of the estimates without each log (`<name>_folds`).
pub fn fold_range(xs: &[f64]) -> Option<(f64, f64)> {
    let lo = xs.iter().copied().reduce(f64::min)?;
    let hi = xs.iter().copied().reduce(f64::max)?;
    Some((lo, hi))
}

/// "; direct 0.0300 ± 1e-5, dynamic 0.0299 ± 3e-4 (z = −0.4), reported: direct; at a bound".
fn evidence_note(p: &ParameterEstimate) -> String {
    let mut out = String::new();
    if let (Some(d), Some(y)) = (&p.direct, &p.dynamic) {
        out.push_str(&format!(
            "; from the markers' stretch {} ± {}, from the motion {} ± {} (z = {}), reported: {}",
            numf(d.value),
            numf(d.stderr),
            numf(y.value),
            numf(y.stderr),
            p.agreement_z.map_or_else(|| "null".to_string(), numf),
            p.source.name()
        ));
    }
    if p.at_bound {
        out.push_str("; <strong>at a bound of its fit range</strong>");
    }
    out
}

/// The parameters of `v` for reading, one part per parameter drawn by `text` and
/// `kind{kind_sep}{kind}` for an elongation law, in alphabetical order (the order of
/// diagnosis.json's keys) and joined by "; "; "–" when there are none.
pub fn parameters_text(
    v: &Parameters,
    kind_sep: &str,
    text: impl Fn(&ParameterEstimate) -> String,
) -> String {
    let mut parts: Vec<(&str, String)> = v.estimates.iter().map(|p| (p.name, text(p))).collect();
    if let Some(kind) = v.kind {
        parts.push(("kind", format!("kind{kind_sep}{}", esc(kind))));
    }
    parts.sort_by(|a, b| a.0.cmp(b.0));
    if parts.is_empty() {
        return "–".into();
    }
    parts
        .into_iter()
        .map(|p| p.1)
        .collect::<Vec<_>>()
        .join("; ")
}

/// "b = 0.03 [0.029, 0.031] (without each log: … to …); kind = quadratic".
fn params(v: &Parameters) -> String {
    parameters_text(v, " = ", |p| {
        let folds = fold_range(&p.folds)
            .map(|(lo, hi)| format!(" (without each log: {} to {})", numf(lo), numf(hi)))
            .unwrap_or_default();
        format!(
            "{} = {} [{}]{folds}{}",
            p.name,
            numf(p.value),
            triple(&p.ci95),
            evidence_note(p)
        )
    })
}

/// A horizontal bar chart as inline SVG: one bar per (label, value), a dashed line at `mark`.
fn bars(rows: &[(String, f64)], mark: f64, unit: &str) -> String {
    let max = rows.iter().map(|r| r.1).fold(mark, f64::max).max(1e-12) * 1.1;
    let (w, bar_h) = (560.0, 22.0);
    let h = rows.len() as f64 * (bar_h + 8.0) + 30.0;
    let mut s =
        format!(r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" role="img">"#);
    for (i, (label, v)) in rows.iter().enumerate() {
        let y = 8.0 + i as f64 * (bar_h + 8.0);
        let len = (v / max * (w - 230.0)).max(0.0);
        let _ = write!(
            s,
            r##"<text x="0" y="{ty}" font-size="13" font-family="sans-serif">{label}</text><rect x="170" y="{y}" width="{len}" height="{bar_h}" fill="#0072B2"/><text x="{tx}" y="{ty}" font-size="12" font-family="sans-serif">{val} {unit}</text>"##,
            ty = y + 16.0,
            label = esc(label),
            tx = 176.0 + len,
            val = num(&Value::from(*v)),
        );
    }
    let mx = 170.0 + mark / max * (w - 230.0);
    let _ = write!(
        s,
        r##"<line x1="{mx}" y1="0" x2="{mx}" y2="{y2}" stroke="#D55E00" stroke-dasharray="4 3"/><text x="{tx}" y="{ty}" font-size="11" fill="#D55E00" font-family="sans-serif">noise floor</text></svg>"##,
        y2 = h - 18.0,
        tx = mx + 3.0,
        ty = h - 4.0
    );
    s
}

/// The figure `stem` of `dir` inlined as SVG with its caption (PNG named beside it).
fn inline_figure(dir: &Path, stem: &str, caption: &str) -> Result<String> {
    let svg = std::fs::read_to_string(dir.join(format!("{stem}.svg")))
        .with_context(|| format!("cannot read figure {stem}.svg"))?;
    let svg = svg.trim_start_matches(|c| c != '<');
    let svg = svg
        .strip_prefix("<?xml")
        .map(|r| r.split_once("?>").map_or(r, |x| x.1))
        .unwrap_or(svg);
    Ok(format!(
        "<figure id=\"{stem}\">{svg}<figcaption>{} (also <code>{stem}.png</code>)</figcaption></figure>",
        esc(caption)
    ))
}

/// Rival effects that mimic the verdict on the recorded gaits, with the gaits that would
/// separate them (`evidence.separating_gaits`).
fn rivals_section(rows: &[SeparatingGait]) -> String {
    if rows.is_empty() {
        return String::new();
    }
    let mut h = String::from(
        "<h2 id=\"rivals\">Effects these gaits barely tell apart</h2><p>A rival effect, fitted to \
         the verdict's predictions on the recorded gaits, reproduces the share below of their \
         signal: on these gaits the two explanations are partly confounded. Recording the \
         separating gait (a gait file written next to this page) makes their predictions differ \
         most: the difference of the net displacement per cycle, √(Δx² + Δy² + (Δθ/2)²) in body \
         lengths, over circles and ellipses inside the shape window.</p><table><tr><th>verdict</th>\
         <th>rival</th><th>share of the signal</th><th>separating gait</th><th>difference per cycle \
         (x, y, θ)</th></tr>",
    );
    for r in rows {
        let _ = write!(
            h,
            "<tr><td>{}</td><td>{}</td><td>{}</td><td><code>{}</code></td><td>{}</td></tr>",
            esc(r.effect),
            esc(r.rival),
            numf(r.share),
            esc(&r.file),
            triple(&r.displacement_difference_per_cycle)
        );
    }
    h.push_str("</table>");
    h
}

/// The "close the loop" section: the nominal-optimal and the corrected-optimal gait on the
/// corrected model (from `replan` of diagnosis.json), or why it was skipped.
fn replan_section(r: Option<&ReplanReport>, dir: &Path) -> Result<String> {
    let mut h = String::new();
    let Some(r) = r else {
        return Ok(h);
    };
    h.push_str("<h2 id=\"replan\">Closing the loop: re-planning the gait</h2>");
    let r = match r {
        ReplanReport::Skipped { skipped } => {
            let _ = write!(h, "<p>Not re-planned: {}.</p>", esc(skipped));
            return Ok(h);
        }
        ReplanReport::Done(r) => r,
    };
    let (objective, direction) = (r.objective, r.direction);
    let comp = match direction {
        "y" => 1,
        "theta" => 2,
        _ => 0,
    };
    let row = |label: &str, p: &geoswim_datadriven::diagnose::report::GaitOutcome| {
        format!(
            "<tr><td>{label}</td><td>{}</td><td>{}</td><td>{}</td></tr>",
            numf(p.displacement[comp]),
            numf(p.cost),
            numf(p.efficiency[comp])
        )
    };
    let _ = write!(
        h,
        "<p>The gait of maximum {objective} along {direction} was optimised (as <code>geoswim optimize</code>) \
         on the nominal model and on the corrected model (the nominal plus the diagnosed effect); \
         each is simulated exactly in that model's minimum-perturbation coordinates. The nominal \
         plan promises its first row; the robot, if the corrected model is right, does the second; \
         re-planning gives the third.</p><table><tr><th>gait, model</th><th>displacement per \
         cycle ({direction})</th><th>metric cost</th><th>efficiency ({direction})</th></tr>{}{}{}</table>\
         <p>Re-planning changes the {objective} on the corrected model by <b>{}</b>. Gait files: \
         <code>gait_nominal_optimal.toml</code>, <code>gait_corrected_optimal.toml</code> (use with \
         <code>geoswim simulate --system corrected_system.toml --gait …</code>).</p>",
        row(
            "nominal-optimal gait, nominal model",
            &r.nominal_optimal.on_nominal
        ),
        row(
            "nominal-optimal gait, corrected model",
            &r.nominal_optimal.on_corrected
        ),
        row(
            "corrected-optimal gait, corrected model",
            &r.corrected_optimal.on_corrected
        ),
        if r.gain.is_finite() {
            format!("{:+.1} %", 100.0 * r.gain)
        } else {
            "n/a".to_string()
        },
    );
    if dir.join("replan_gaits.svg").exists() {
        h.push_str(&inline_figure(
            dir,
            "replan_gaits",
            "The two gaits in shape space: planned on the nominal model and re-planned on the corrected one",
        )?);
    }
    Ok(h)
}

/// The diagnosis page. `figures` are (stem, caption) of SVG files in `dir`: `velocity_*`
/// go into the before/after section, `where_*` into the where section, the rest
/// (trajectories) after the ranking.
pub fn diagnosis_html(
    report: &DiagnosisReport,
    dir: &Path,
    figures: &[(String, String)],
) -> Result<String> {
    let effect = report.effect.as_str();
    let gap = &report.gap;
    let verdict = match effect {
        "none" => "No effect beyond noise: the gap between model and robot is at the noise floor."
            .to_string(),
        "unknown" => "A structured gap remains that no effect in the library explains.".to_string(),
        e => format!(
            "The gap is explained by <b>{}</b>: {}.",
            esc(e),
            params(&report.parameters)
        ),
    };
    let verdict = format!("{verdict} Why: {}.", esc(&report.why));
    let mut h = String::new();
    let _ = write!(
        h,
        r##"<!DOCTYPE html><html lang="en"><head><meta charset="utf-8"><title>geoswim diagnosis: {effect}</title>
<style>body{{font-family:sans-serif;max-width:1000px;margin:2em auto;padding:0 1em;color:#222;line-height:1.45}}
table{{border-collapse:collapse;margin:1em 0}}td,th{{border:1px solid #bbb;padding:4px 8px;text-align:left;font-size:14px}}
th{{background:#eee}}nav a{{margin-right:1em}}.verdict{{font-size:1.3em;padding:.8em 1em;background:#eef5fb;border-left:6px solid #0072B2}}
figure{{margin:1.5em 0}}figcaption{{font-size:14px;color:#555}}svg{{max-width:100%;height:auto}}code{{background:#f3f3f3;padding:0 3px}}</style></head><body>
<h1>Sim-to-real diagnosis</h1>
<p>Nominal model: <code>{system}</code>. Logs: {logs}. Convention ξ = −A(α) α̇; velocities in body lengths per second and rad/s.</p>
<p class="verdict" id="verdict">Verdict: <b>{effect}</b> (confidence {conf}). {verdict}</p>
<nav><a href="#shrink">how far the gap shrinks</a><a href="#before-after">before/after body velocities</a><a href="#where">where</a><a href="#ranking">which effect</a><a href="#trajectories">trajectories</a>{replan_link}<a href="#method">method</a></nav>
<h2 id="shrink">How far the gap shrinks (held-out gaits)</h2>
<table><tr><th></th><th>RMSE (v<sub>x</sub>/L, v<sub>y</sub>/L, ω)</th><th>gap / noise floor</th><th>displacement-per-cycle error (x, y, θ)</th></tr>
<tr><td>nominal</td><td>{b_rmse}</td><td>{b_g}</td><td>{b_d}</td></tr>
<tr><td>with the verdict</td><td>{a_rmse}</td><td>{a_g}</td><td>{a_d}</td></tr></table>
<p>Shrink 1 − RMSE<sub>after</sub>/RMSE<sub>before</sub> = <b>{shrink}</b>; share of the excess over the noise floor explained: {expl}. Noise floor RMSE: {floor}.</p>
"##,
        effect = esc(effect),
        replan_link = if report.replan.is_none() {
            ""
        } else {
            "<a href=\"#replan\">re-planning</a>"
        },
        system = esc(&report.nominal.system),
        logs = report.evidence.folds.len(),
        conf = numf(report.confidence),
        b_rmse = triple(&gap.before.rmse),
        b_g = numf(gap.before.gap_ratio),
        b_d = triple(&gap.before.displacement_per_cycle),
        a_rmse = triple(&gap.after.rmse),
        a_g = numf(gap.after.gap_ratio),
        a_d = triple(&gap.after.displacement_per_cycle),
        shrink = numf(gap.shrink),
        expl = numf(gap.explained_fraction_of_excess),
        floor = triple(&report.noise_floor.rmse),
    );
    // before/after, log by log
    let _ = write!(
        h,
        "<h2 id=\"before-after\">Before and after: body velocities of each held-out log</h2>\
         <p>Each log is held out in turn: the effect is fitted on the others and predicts this \
         one. Before = the nominal model, after = the model with the verdict's effect. \
         RMSE (v<sub>x</sub>/L, v<sub>y</sub>/L, ω) per log:</p>\
         <table><tr><th>log</th><th>frames</th><th>before</th><th>after</th></tr>"
    );
    for l in &gap.per_log {
        let _ = write!(
            h,
            "<tr><td>{}</td><td>{}</td><td>{}</td><td>{}</td></tr>",
            esc(&crate::diagnosis::short_name(&l.name)),
            l.frames,
            triple(&l.before.rmse),
            triple(&l.after.rmse),
        );
    }
    h.push_str("</table>");
    for (stem, caption) in figures.iter().filter(|f| f.0.starts_with("velocity_")) {
        h.push_str(&inline_figure(dir, stem, caption)?);
    }
    let names = ["v_x", "v_y", "ω"];
    let (floor, before) = (report.noise_floor.rmse, gap.before.rmse);
    {
        // a non-finite number was null in the JSON this page was first drawn from
        let or = |x: f64, d: f64| if x.is_finite() { x } else { d };
        let rows: Vec<(String, f64)> = (0..3)
            .map(|c| {
                (
                    format!("{} (nominal)", names[c]),
                    or(before[c], 0.0) / or(floor[c], 1.0).max(1e-300),
                )
            })
            .collect();
        let _ = write!(
            h,
            "<h2>Where: which component</h2><p>RMSE of the nominal model's prediction in units of the noise floor.</p>{}",
            bars(&rows, 1.0, "× floor")
        );
    }
    let w = &report.where_;
    let _ = write!(
        h,
        "<h2 id=\"where\">Where: shape space and gait phase</h2><p>Largest gap in component <b>{}</b>; {} of {} shape cells identifiable (rcond-adaptive neighbourhoods). Peak of the phase-binned residual at phase {} of the cycle; harmonic amplitudes 1f {}, 2f {}, 3f {}.</p>",
        esc(w.component),
        w.identifiable_cells,
        w.cells,
        w.phase.map_or_else(|| "null".to_string(), numf),
        numf(w.harmonics.f1),
        numf(w.harmonics.f2),
        numf(w.harmonics.f3),
    );
    let m = w.nd.as_ref().map_or(2, |n| n.shape_variables);
    if let Some(nd) = &w.nd {
        let _ = write!(
            h,
            "<p>In {} shape variables the cells are the nodes of an {}<sup>{}</sup> grid (the \
             m-D kNN fit); the maps below are projections onto coordinate planes: {}.</p>",
            nd.shape_variables,
            nd.nodes_per_axis,
            nd.shape_variables,
            esc(nd.projection)
        );
    }
    h.push_str("<table><tr>");
    for i in 1..=m {
        let _ = write!(h, "<th>α{}</th>", subscript(i));
    }
    h.push_str("<th>|ΔA|</th><th>stderr</th><th>rcond</th></tr>");
    for c in w.shape_cells_detail.iter().take(8) {
        h.push_str("<tr>");
        for a in &c.alpha {
            let _ = write!(h, "<td>{}</td>", numf(*a));
        }
        let _ = write!(
            h,
            "<td>{}</td><td>{}</td><td>{}</td></tr>",
            numf(c.gap),
            numf(c.stderr),
            numf(c.rcond)
        );
    }
    h.push_str("</table>");
    for (stem, caption) in figures.iter().filter(|f| f.0.starts_with("where_")) {
        h.push_str(&inline_figure(dir, stem, caption)?);
    }
    h.push_str("<h2 id=\"ranking\">Which effect: the ranking</h2><table><tr><th>effect</th><th>parameters [95 % CI]</th><th>CV RMSE</th><th>ΔBIC</th><th>candidate</th></tr>");
    for r in &report.ranking {
        let _ = write!(
            h,
            "<tr><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td></tr>",
            esc(r.label),
            params(&r.parameters),
            numf(r.cv_rmse_combined),
            numf(r.delta_bic),
            if r.candidate { "yes" } else { "no" }
        );
    }
    h.push_str("</table>");
    let rest: Vec<&(String, String)> = figures
        .iter()
        .filter(|f| !f.0.starts_with("velocity_") && !f.0.starts_with("where_"))
        .collect();
    if !rest.is_empty() {
        h.push_str(
            "<h2 id=\"trajectories\">Held-out trajectories</h2><p>The body velocities integrated \
             into the path of the base frame: measured, nominal model, and with the verdict.</p>",
        );
        for (stem, caption) in rest {
            h.push_str(&inline_figure(dir, stem, caption)?);
        }
    }
    if let Some(s) = &report.evidence.stretch_vs_curvature {
        let _ = write!(
            h,
            "<h2>Direct evidence: stretch against curvature</h2><p>Measured actuator stretch λ − 1 regressed on κ² (one intercept per actuator, for calibration offsets) gives b = {} ± {} (R² {}); on |κ|, b = {} ± {} (R² {}), from {} frame–actuator samples; standard errors from a block bootstrap over one-second blocks, widened to the jackknife over logs and actuators. An elongation is reported only when this estimate changes the predictions and agrees with the fit to the motion.</p>",
            numf(s.quadratic.b),
            numf(s.quadratic.stderr),
            numf(s.quadratic.r2),
            numf(s.absolute.b),
            numf(s.absolute.stderr),
            numf(s.absolute.r2),
            s.samples
        );
    }
    h.push_str(&rivals_section(&report.evidence.separating_gaits));
    h.push_str(&replan_section(report.replan.as_ref(), dir)?);
    {
        let rows = &report.evidence.frames_per_log;
        h.push_str("<h2>Frames</h2><p>Frames in each log, those usable (every actuator's markers seen, away from the smoother's edges), and those the velocity comparison used (evenly thinned).</p><table><tr><th>log</th><th>in the log</th><th>usable</th><th>in velocity fits</th></tr>");
        for r in rows {
            let _ = write!(
                h,
                "<tr><td>{}</td><td>{}</td><td>{}</td><td>{}</td></tr>",
                esc(&crate::diagnosis::short_name(&r.path.to_string_lossy())),
                r.frames_in_log,
                r.usable_frames,
                r.frames_in_velocity_fits
            );
        }
        h.push_str("</table>");
    }
    let _ = write!(
        h,
        "<h2 id=\"method\">Method</h2><p>Each effect is fitted in the <em>position domain</em>: the model is integrated along the measured shape path over {} windows of {} s and compared with the measured change of pose, weighted by each window's noise (so that noise in the differentiated shape biases nothing). ΔBIC counts windows, not frames; cross-validation leaves one log out; intervals are the larger of a block bootstrap and the leave-one-log-out jackknife, clipped to the parameter's domain. <strong>Confidence</strong> is the BIC weight of the verdict among the effects that passed every test and the nominal model: the posterior probability of the verdict under equal prior odds, given these alternatives only. Full numbers in <code>diagnosis.json</code>.</p></body></html>",
        report.evidence.position_domain.windows,
        numf(report.evidence.position_domain.window_s)
    );
    Ok(h)
}

/// The subscript digits of `i` (α₁, α₁₂, …).
pub fn subscript(i: usize) -> String {
    i.to_string()
        .chars()
        .map(|c| match c.to_digit(10) {
            Some(d) => char::from_u32(0x2080 + d).unwrap_or(c),
            None => c,
        })
        .collect()
}
