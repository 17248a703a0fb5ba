//! The demo's index page: one section per step (presets, the optimal gait, the synthetic
//! robot, its empirical connection, the diagnosis), figures linked with alt text and captions.

use super::*;

/// A figure of the index: a linked image with alt text and a caption.
pub(super) fn figure(src: &str, alt: &str, caption: &str) -> String {
    format!(
        "<figure><a href=\"{s}\"><img src=\"{s}\" alt=\"{a}\" loading=\"lazy\"></a>\
         <figcaption>{c}</figcaption></figure>",
        s = esc(src),
        a = esc(alt),
        c = caption
    )
}

/// "α₁ ∈ [lo, hi], α₂ ∈ [lo, hi]" of a field's `grid.range` (three significant digits).
pub(super) fn range_text(range: &Value) -> String {
    let r = |k: usize| -> String {
        let v = |i: usize| {
            range[k][i]
                .as_f64()
                .map_or("?".into(), |x| format!("{x:.3}"))
        };
        format!("[{}, {}]", v(0), v(1))
    };
    format!("α₁ ∈ {}, α₂ ∈ {}", r(0), r(1))
}

pub(super) fn link(href: &str, text: &str) -> String {
    format!("<a href=\"{}\">{}</a>", esc(href), esc(text))
}

pub(super) fn rel(path: &Path, root: &Path) -> String {
    path.strip_prefix(root)
        .unwrap_or(path)
        .to_string_lossy()
        .replace('\\', "/")
}

pub(super) fn html_presets(
    html: &mut String,
    presets: &serde_json::Map<String, Value>,
    n: usize,
) -> Result<()> {
    let _ = write!(
        html,
        "<section id=\"presets\"><h2>1. Three swimmers, their connections and curvatures</h2>\
         <p>For each preset the <em>local connection</em> A(α) maps shape velocities to body \
         velocities, <strong>ξ = −A(α) α̇</strong> (rows x, y, θ; columns the two shape \
         variables). The quiver plots show each row of −A as a vector field over the \
         {n}×{n} shape grid: moving the shape along an arrow pushes the body along that \
         component, and the colour is how strongly. The <em>constraint curvature</em> \
         DA = −(∂A₂/∂α₁ − ∂A₁/∂α₂) + [A₁, A₂] (diverging map, blue negative, red positive, \
         black line = zero level) is how much a small loop around a shape moves the body: a \
         gait gains displacement where it encloses DA of one sign. The metric ellipses are \
         the shape changes of unit power cost; the shape-space plot draws the body at a few \
         shapes. All maps are colour-blind safe (viridis, RdBu).</p>"
    );
    for name in PRESETS {
        let field = &presets[name]["field"];
        let _ = write!(
            html,
            "<h3 id=\"preset-{name}\">{name}</h3><p>Base frame {}, grid {}×{} over {}. Data: {}, {}, {}, {}.</p><div class=\"grid\">",
            esc(field["base_frame"].as_str().unwrap_or("?")),
            n,
            n,
            range_text(&field["grid"]["range"]),
            link(&format!("{name}/connection.npz"), "connection.npz"),
            link(&format!("{name}/connection.csv"), "connection.csv"),
            link(&format!("{name}/connection.json"), "connection.json"),
            link(&format!("{name}/shape_space.csv"), "shape_space.csv"),
        );
        html.push_str(&figure(
            &format!("{name}/shape_space.png"),
            &format!(
                "{name}: small drawings of the body at a grid of shapes, coloured by curvature"
            ),
            "<b>Shape space.</b> The body at each shape, in its base frame (head = black dot), \
             coloured by curvature. Move right to change α₁, up to change α₂.",
        ));
        html.push_str(&figure(
            &format!("{name}/metric.png"),
            &format!("{name}: unit-cost ellipses of the power metric over the shape plane"),
            "<b>Power metric M(α).</b> Each ellipse holds the shape changes of unit cost: \
             small ellipses mark expensive shapes, long axes the cheap directions.",
        ));
        html.push_str(&figure(
            &format!("{name}/connection_x.png"),
            &format!("{name}: quiver plot of the x row of minus A over the shape plane"),
            "<b>−A<sub>x</sub>.</b> The shape direction that pushes the body forward; look for \
             where the arrows are long (bright) and how they turn: a loop that runs along \
             them on one side and against them on the other gains net x.",
        ));
        html.push_str(&figure(
            &format!("{name}/ccf_x.png"),
            &format!("{name}: heat map of the x constraint curvature with its zero contour"),
            "<b>DA<sub>x</sub>.</b> Forward motion per enclosed shape area. The best forward \
             gaits enclose one colour and follow the black zero line.",
        ));
        for (row, sym, what) in [("y", "y", "sideways"), ("theta", "θ", "turning")] {
            html.push_str(&figure(
                &format!("{name}/connection_{row}.png"),
                &format!("{name}: quiver plot of the {row} row of minus A over the shape plane"),
                &format!("<b>−A<sub>{sym}</sub>.</b> The shape direction of {what} motion."),
            ));
            html.push_str(&figure(
                &format!("{name}/ccf_{row}.png"),
                &format!(
                    "{name}: heat map of the {row} constraint curvature with its zero contour"
                ),
                &format!(
                    "<b>DA<sub>{sym}</sub>.</b> Net {what} motion per enclosed area; a forward \
                     gait should enclose as little net DA<sub>{sym}</sub> as it can."
                ),
            ));
        }
        html.push_str("</div>");
    }
    html.push_str("</section>");
    Ok(())
}

/// The verdict's parameters for reading: "b = 0.0485 (95 % CI 0.0483 to 0.0488); kind
/// quadratic" (HTML-escaped).
pub(super) fn params_text(v: &Parameters) -> String {
    geoswim_output::report::parameters_text(v, " ", |p| {
        let folds = geoswim_output::report::fold_range(&p.folds)
            .map(|(lo, hi)| {
                format!(
                    "; without each log {} to {}",
                    num(&lo.into()),
                    num(&hi.into())
                )
            })
            .unwrap_or_default();
        format!(
            "{} = {} (95 % CI {} to {}{folds})",
            esc(p.name),
            num(&p.value.into()),
            num(&p.ci95[0].into()),
            num(&p.ci95[1].into())
        )
    })
}

pub(super) fn num(v: &Value) -> String {
    match v.as_f64() {
        Some(x) if x.is_finite() => format!("{x:.4}"),
        _ => "–".into(),
    }
}

/// Words for the sign of the x displacement: (`+x`/`−x`, `grows`/`falls`).
pub fn travel_words(efficiency_x: f64) -> (&'static str, &'static str) {
    if efficiency_x < 0.0 {
        ("−x", "falls")
    } else {
        ("+x", "grows")
    }
}

pub(super) fn html_optimal(html: &mut String, s: &Value) {
    let (toward, x_moves) = travel_words(s["efficiency_x"].as_f64().unwrap_or(f64::NAN));
    let _ = write!(
        html,
        "<section id=\"optimal\"><h2>2. The most efficient gait of the piecewise swimmer</h2>\
         <p>The optimiser moves the Fourier coefficients (order 4) of a closed shape loop to \
         maximise the <em>efficiency</em> along x: net displacement in minimum-perturbation \
         (optimal) coordinates per unit metric path length. Result: efficiency x = \
         <strong>{}</strong> body lengths per unit cost, net displacement per period \
         (optimal coordinates) ({}, {}, {}), cost {} ({}, {} iterations): the swimmer \
         travels towards {toward}. In optimal \
         coordinates the constraint curvature DA<sub>x</sub> is what the loop encloses: it \
         hugs the region of one sign. Over a few periods the swimmer advances along a \
         wiggly path; the traces show the wiggle in the base frame and how the optimal \
         coordinates remove most of it. Data: {}, {}, {}, {}.</p><div class=\"grid\">",
        num(&s["efficiency_x"]),
        num(&s["displacement_optimal"][0]),
        num(&s["displacement_optimal"][1]),
        num(&s["displacement_optimal"][2]),
        num(&s["cost"]),
        esc(s["status"].as_str().unwrap_or("?")),
        s["iterations"],
        link("optimal/gait.toml", "gait.toml"),
        link("optimal/optimize.json", "optimize.json"),
        link("optimal/simulation.json", "simulation.json"),
        link("optimal/trajectory_periods.csv", "trajectory_periods.csv"),
    );
    html.push_str(&figure(
        "optimal/ccf_optimal_x.png",
        "heat map of the x constraint curvature in optimal coordinates with the optimal gait drawn over it",
        "<b>The gait on DA<sub>x</sub></b> in optimal coordinates (arrow: direction of travel). \
         Look for the loop hugging the zero contour: it encloses as much DA<sub>x</sub> of one \
         sign as its cost allows.",
    ));
    html.push_str(&figure(
        "optimal/ccf_optimal_y.png",
        "heat map of the y constraint curvature in optimal coordinates with the gait",
        "<b>The gait on DA<sub>y</sub>.</b> The same loop encloses red and blue about equally: \
         little net sideways motion.",
    ));
    html.push_str(&figure(
        "optimal/swim.gif",
        "animation of the piecewise swimmer executing the optimal gait, body coloured by curvature",
        "<b>The swimmer executing the gait</b>, body coloured by curvature, with the trace of \
         its base frame and a grey ghost after each period (frame data: \
         <a href=\"optimal/swim.csv\">swim.csv</a>).",
    ));
    html.push_str(&figure(
        "optimal/race.gif",
        "animation racing the optimal gait against a circle gait in two lanes",
        "<b>A race</b> against a circle of similar amplitude: compare how far each gets per \
         period for its cost (efficiencies in the legend; \
         <a href=\"optimal/race.csv\">race.csv</a>).",
    ));
    html.push_str(&figure(
        "optimal/xy_trajectory.png",
        "x-y trajectory of the base frame over a few periods with the body drawn after each period",
        "<b>x–y trajectory</b> of the base frame over a few periods, with the body after each \
         period: a steady advance along x under a figure-eight wiggle.",
    ).replace("along x", &format!("towards {toward}")));
    html.push_str(
        &figure(
            "optimal/displacement.png",
            "x, y and theta of the body over time in the base frame and in optimal coordinates",
            "<b>Displacement traces</b> x(t), y(t), θ(t). In the base frame (black) y and θ swing \
         within each period; in optimal coordinates (orange) they stay near zero and x X_MOVES \
         almost linearly, which is why DA in these coordinates predicts the net motion.",
        )
        .replace("X_MOVES", x_moves),
    );
    html.push_str("</div></section>");
}

pub(super) fn html_robot(
    html: &mut String,
    summary: &Value,
    empirical: &Value,
    report: &DiagnosisReport,
    found: bool,
    verdict: &str,
) {
    let logs = summary["robot"]["logs"]
        .as_array()
        .cloned()
        .unwrap_or_default();
    let mut list = String::new();
    for l in &logs {
        let log = l["log"].as_str().unwrap_or("");
        let gait = l["gait"].as_str().unwrap_or("");
        let _ = write!(
            list,
            "<li>{} ({} frames × {} markers; truth: {})</li>",
            link(log, &format!("{gait}.mcap")),
            l["frames"],
            l["markers"],
            link(
                &format!("robot/{gait}_truth.csv"),
                &format!("{gait}_truth.csv")
            ),
        );
    }
    let _ = write!(
        html,
        "<section id=\"robot\"><h2>3. A synthetic soft-snake robot</h2>\
         <p>The robot is the piecewise swimmer with an elongation the model does not know: \
         each segment stretches with its curvature, λ = 1 + bκ² with b = {WITHHELD_B} \
         (withheld from everything below). A simulated motion-capture system films it \
         (0.22 m body, 3 markers per actuator, 120 Hz, 0.3 mm marker noise, rare dropouts) on \
         three gaits and writes geoswim MCAP logs: a lawnmower that sweeps the shape plane \
         (for the regression), a circle and an ellipse (held out). The nominal model is the \
         inextensible piecewise swimmer ({}).</p><ul>{list}</ul></section>",
        link("robot/nominal.toml", "nominal.toml"),
    );
    let _ = write!(
        html,
        "<section id=\"empirical\"><h2>4. Its empirical connection</h2>\
         <p>At each node of a grid the body velocity is regressed on the shape velocity over \
         the nearest samples of the lawnmower log (rcond-adaptive neighbourhoods, six-term \
         model ξ = J α̇ + ∂J (α̇ ⊗ δ), A = −J); nodes without enough independent samples are \
         hatched. {} of the nodes are supported, from {} samples; the largest relative \
         difference from the nominal model's A is {}. The fit predicts the held-out circle's \
         body velocity with relative RMS errors (x, y, θ) {}. Data: {}, {}.</p><div class=\"grid\">",
        empirical["supported"],
        empirical["samples"],
        num(&empirical["model_comparison"]["max_error_relative"]),
        empirical["holdout"]["rmse_relative"]
            .as_array()
            .map(|a| a.iter().map(num).collect::<Vec<_>>().join(", "))
            .unwrap_or_else(|| "–".into()),
        link("empirical/empirical.npz", "empirical.npz"),
        link("empirical/empirical.json", "empirical.json"),
    );
    for (f, alt, cap) in [
        (
            "empirical/empirical_A_x.png",
            "quiver plot of the empirical minus A x row",
            "<b>Empirical −A<sub>x</sub></b> from the lawnmower log; compare with the nominal \
             model's beside it: differences are what the robot does that the model does not.",
        ),
        (
            "empirical/model_A_x.png",
            "quiver plot of the nominal model's minus A x row",
            "<b>Nominal model −A<sub>x</sub></b> on the same grid.",
        ),
        (
            "empirical/empirical_ccf_x.png",
            "heat map of the empirical x constraint curvature",
            "<b>Empirical DA<sub>x</sub></b> (hatched: nodes without enough independent samples).",
        ),
        (
            "empirical/support.png",
            "sequential heat map of the neighbourhood size with the sampled shape path",
            "<b>Support:</b> neighbourhood size k over the sampled shapes, with the lawnmower's \
             shape path; the fit is trustworthy where the path is dense.",
        ),
        (
            "empirical/holdout_velocity_x.png",
            "measured and predicted body velocity x of the held-out circle log over time",
            "<b>Held-out circle:</b> measured ξ<sub>x</sub> and the empirical connection's \
             prediction.",
        ),
        (
            "empirical/stderr_x.png",
            "sequential heat map of the standard error of the x row",
            "<b>Standard error of A<sub>x</sub></b>: small where the data pin A down.",
        ),
    ] {
        html.push_str(&figure(f, alt, cap));
    }
    html.push_str("</div></section>");
    let class = if found { "ok" } else { "bad" };
    let _ = write!(
        html,
        "<section id=\"diagnosis\"><h2>5. The diagnosis</h2>\
         <p>The diagnosis compares the robot's logs with the nominal model: it estimates the \
         noise floor, fits each candidate effect of its library (elongation laws, drag ratio, \
         head drag, marker offset) by Levenberg–Marquardt, holds each gait out in turn, and \
         ranks the effects by held-out error and BIC. Verdict: <strong>{}</strong>, \
         parameters {}, confidence {}; on held-out gaits the gap shrinks by {} %.</p>\
         <p class=\"{class}\" id=\"check\">{}</p>\
         <p>The full report: {} (data: {}).</p><div class=\"grid\">",
        esc(&report.effect),
        params_text(&report.parameters),
        num(&report.confidence.into()),
        if report.gap.shrink.is_finite() {
            format!("{:.0}", 100.0 * report.gap.shrink)
        } else {
            "–".into()
        },
        esc(verdict),
        link("diagnosis/report.html", "diagnosis/report.html"),
        link("diagnosis/diagnosis.json", "diagnosis.json"),
    );
    let held = held_out_index(report, "circle.mcap");
    let velocity = format!("diagnosis/velocity_{held}.png");
    let trajectory = format!("diagnosis/trajectory_{held}.png");
    for (f, alt, cap) in [
        (
            velocity.as_str(),
            "body velocity components of the held-out circle log over time: measured, nominal model and with the effect found",
            "<b>Before/after body velocities</b> of the held-out circle: v<sub>x</sub>, \
             v<sub>y</sub>, ω measured (black), predicted by the nominal model (orange, before) \
             and by the model with the elongation fitted without this log (blue, after). Look \
             at v<sub>x</sub>: the nominal model gets the forward velocity wrong, the found \
             effect lies on the measurement.",
        ),
        (
            trajectory.as_str(),
            "held-out trajectory measured, predicted by the nominal model and with the fitted effect",
            "<b>The held-out circle's path</b>, integrated from the measured and predicted body \
             velocities: the nominal model falls behind, the found effect keeps up.",
        ),
        (
            "diagnosis/where_connection.png",
            "sequential heat map of where the empirical and nominal connections differ, unidentifiable cells hatched",
            "<b>Where the gap lies:</b> |A<sub>emp</sub> − A<sub>nominal</sub>| over the shape \
             plane (hatched: not identifiable). The gap grows with the curvature, away from the \
             straight shape at the centre, as an elongation λ = 1 + bκ² predicts.",
        ),
        (
            "diagnosis/where_phase.png",
            "residual of the nominal model binned by gait phase",
            "<b>The nominal model's residual by gait phase:</b> a smooth, periodic curve, so the \
             error is systematic, not noise.",
        ),
    ] {
        html.push_str(&figure(f, alt, cap));
    }
    html.push_str("</div></section>");
}

/// The 1-based number of the held-out fold whose log is named `file` (as in the diagnosis'
/// figure names), or 1.
pub(super) fn held_out_index(report: &DiagnosisReport, file: &str) -> usize {
    report
        .gap
        .per_log
        .iter()
        .position(|l| geoswim_output::diagnosis::short_name(&l.name) == file)
        .map_or(1, |i| i + 1)
}

pub(super) fn page(body: &str, verdict: &str, found: bool) -> String {
    let class = if found { "ok" } else { "bad" };
    format!(
        "<!doctype html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">\
         <meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\
         <title>geoswim demo</title><style>\
         body{{font-family:'DejaVu Sans',sans-serif;max-width:1280px;margin:auto;padding:0 1.2em 3em;line-height:1.5;color:#222}}\
         h1{{margin-bottom:0.2em}} h2{{margin-top:2.2em;border-bottom:1px solid #ccc}}\
         .grid{{display:grid;grid-template-columns:repeat(auto-fill,minmax(520px,1fr));gap:1.4em 1.2em;align-items:start}}\
         figure{{margin:0}} img{{width:100%;height:auto;border:1px solid #ddd;display:block}}\
         figcaption{{font-size:0.92em;color:#333;margin-top:0.3em}} code{{background:#f3f3f3;padding:0 0.2em}}\
         nav.toc{{background:#f7f7f7;border:1px solid #ddd;padding:0.4em 1.2em;margin:1em 0}}\
         nav.toc ol{{margin:0.3em 0;padding-left:1.4em}} nav.toc li{{margin:0.15em 0}}\
         .ok{{background:#e6f4ea;padding:0.6em;border-left:4px solid #1b7f3b}}\
         .bad{{background:#fdecea;padding:0.6em;border-left:4px solid #b3261e}}\
         </style></head><body>\
         <h1>geoswim demo</h1>\
         <p>Geometric mechanics of drag-dominated swimmers, from built-in data, in one run of \
         <code>geoswim demo</code>. Convention throughout: <strong>ξ = −A(α) α̇</strong>, body \
         velocity ξ = (x, y, θ) in the base frame, shape α in rad per body length, lengths in \
         body lengths. Summary of the run: <a href=\"demo.json\">demo.json</a>.</p>\
         <p class=\"{class}\">{}</p>\
         <nav class=\"toc\"><b>Contents</b><ol>\
         <li><a href=\"#presets\">Three swimmers: connections, curvatures, metrics, shape spaces</a> \
         (<a href=\"#preset-purcell\">purcell</a>, <a href=\"#preset-serpenoid\">serpenoid</a>, \
         <a href=\"#preset-piecewise\">piecewise</a>)</li>\
         <li><a href=\"#optimal\">The most efficient gait of the piecewise swimmer</a>: the loop \
         on DA, the animation, a race, trajectories</li>\
         <li><a href=\"#robot\">A synthetic soft-snake robot</a> with a withheld elongation</li>\
         <li><a href=\"#empirical\">Its empirical connection</a> from the logs</li>\
         <li><a href=\"#diagnosis\">The diagnosis</a>: before/after body velocities, where the gap \
         lies, <a href=\"diagnosis/report.html\">the full report</a></li></ol></nav>\
         {body}</body></html>\n",
        esc(verdict)
    )
}
