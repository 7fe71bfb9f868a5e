//! The part of the reproduction report beyond the thesis's own method: Model 2 with its Table 2.1 wings flown
//! on its time-periodic model about the exact hover, the flight envelope, the wing-mass and speed studies
//! redone there, and the closed-loop Floquet answer to the bandwidth question; with the figures.

use hawkmoth::analysis::averaging::Coordinates;
use hawkmoth::analysis::beatmap::hover_from;
use hawkmoth::analysis::envelope::{envelope, lift_peak};
use hawkmoth::control::Weights;
use hawkmoth::flight::hover::{design_hover, fly, Feedback};
use hawkmoth::flight::scenario::ClosedLoopRun;
use hawkmoth::flight::scenario::Scenario;
use hawkmoth::model::dynamics::{Model, Plant};
use hawkmoth::model::params::Params;
use hawkmoth::studies::robustness::{exact_speed_study, exact_wing_mass_study, floquet_bandwidth};
use hawkmoth_service::plot::{render_svg, Panel, Series, Style};
use hawkmoth_service::support::CliError;

type Result<T> = std::result::Result<T, CliError>;

/// The document the section goes into (the report's line writer).
pub trait Lines {
    /// Appends a line.
    fn line(&mut self, s: &str);
    /// A table header.
    fn header(&mut self, cols: &[&str]);
    /// A table row.
    fn row(&mut self, cols: &[String]);
}

fn tail(r: &ClosedLoopRun, period: f64) -> String {
    match (&r.diverged, r.final_beat_mean(period, 10)) {
        (Some(_), _) => "diverged".into(),
        (None, Some(m)) => format!("{} / {}", crate::format::signed(m[0], 4), crate::format::signed(m[1], 4)),
        (None, None) => "–".into(),
    }
}

fn saturated(r: &ClosedLoopRun) -> String {
    let names = ["φ₀", "α_m", "α₀"];
    let s: Vec<String> =
        r.saturation.iter().zip(names).filter_map(|(s, n)| s.first.map(|t| format!("{n} from {t:.2} s"))).collect();
    if s.is_empty() {
        "none".into()
    } else {
        s.join(", ")
    }
}

/// Writes the section; returns the figures `(file name, SVG)`.
/// `time_domain` is where the time-domain bandwidth study loses the periodic Model 1: the last input
/// crossover it flies and the first it does not.
pub fn section(
    d: &mut dyn Lines,
    base: Params,
    time_domain: (Option<f64>, Option<f64>),
) -> Result<Vec<(String, String)>> {
    let n = 100;
    let mut figures = Vec::new();
    let m1 = Plant::new(base, Model::M1)?;
    let m2 = Plant::new(base, Model::M2)?;
    let period = m2.period();
    d.line("## Flying the real vehicle: Model 2 on its exact hover (beyond the thesis)");
    d.line("");
    d.line(
        "The thesis designs on the first-order averaged model (section 3.1) and flies Model 1. With the wing mass of",
    );
    d.line("Table 2.1 (47 mg per wing, 3 % of the body), the time-periodic Model 2 does not hover at the averaged trim and");
    d.line("the thesis's continuous servo, fed the wing-beat ripple, saturates α_m. Everything below is produced by");
    d.line("`hawkmoth trim --periodic`, `hawkmoth floquet`, `hawkmoth scenario --feedback …` and `hawkmoth study");
    d.line("envelope|wing-mass|speed|floquet` at 100 RK4 steps per beat.");
    d.line("");
    d.line("### The exact hover and the envelope");
    d.line("");
    d.header(&[
        "model",
        "thesis α_m (deg)",
        "averaged trim α_m (deg)",
        "exact hover α_m (deg)",
        "q ripple (rad/s p-p)",
        "Floquet exponents at the exact hover",
        "lift peak α_m (deg)",
        "fastest climb (m/s)",
        "fastest descent (m/s)",
        "fastest level horizontal (m/s)",
    ]);
    let mut m2_hover_envelope = None;
    for (name, p, thesis) in [("1", &m1, "25.219"), ("2", &m2, "27.17")] {
        let avg = hawkmoth::analysis::averaging::Averaged::first(p.clone());
        let t = hawkmoth::analysis::trim::trim(&avg, 0.0)?;
        let h = hover_from(p, &avg, &t, n)?;
        let peak = lift_peak(p, &h)?;
        let e = envelope(p, &h)?;
        let ex: Vec<String> =
            h.map.exponents()?.iter().map(|z| format!("{:.2}{}j", z.re, crate::format::signed(z.im, 2))).collect();
        d.row(&[
            name.into(),
            thesis.into(),
            format!("{:.3}", t.controls[1].to_degrees()),
            format!("{:.3}", h.controls[1].to_degrees()),
            format!("{:.1}", h.q_ripple),
            ex.join(", "),
            format!("{:.2}", peak.alpha_m.to_degrees()),
            format!("{:.3} (lift peak: {:.3})", e.climb.speed, peak.climb_speed),
            format!("{:.3}", e.descent.speed),
            format!("{:.3}", e.horizontal.speed),
        ]);
        if p.model() == Model::M2 {
            m2_hover_envelope = Some((h, e));
        }
    }
    d.line("");
    d.line(
        "The exact hover solves beat-mean u = w = 0 and θ = 90° on the periodic orbit itself (Newton on the shooting",
    );
    d.line(
        "solution). The envelope edges are continuation in the beat-mean speed with the body upright, to 2 mm/s; the",
    );
    d.line(
        "climb edge is the lift peak, where more α_m gives less lift, found independently by maximising the climb of",
    );
    d.line(
        "symmetric strokes over α_m. With the thesis's three stroke controls, Model 2 can barely climb. Descent ends",
    );
    d.line("where α_m reaches 0. The hover controllers clamp α_m at the lift peak.");
    d.line("");

    // Flights.
    d.line("### Nominal Model 2 in closed loop, per feedback kind");
    d.line("");
    d.line("Every run starts on the exact hover orbit, 5 s, default weights (`Weights::default`). Beat-mean deviations over");
    d.line(
        "the last ten beats. `continuous` is the thesis's servo (designed on the averaged model, fed the instantaneous",
    );
    d.line(
        "state), moved to the exact hover; `beat-mean` is the same design fed the mean of the last beat (10 samples,",
    );
    d.line("delay-compensated); `beat-map` is a discrete LQ servo on the beat-to-beat map, updated once per beat.");
    d.line("");
    d.header(&["controller (designed on)", "feedback", "command", "final beat-mean u / w (m/s)", "on a limit"]);
    let (m2_hover, m2_envelope) = m2_hover_envelope.ok_or_else(|| CliError::Other("no Model 2 row".into()))?;
    let start = m2_hover.map.start;
    let commands: [(&str, [f64; 3]); 6] = [
        ("none", [0.0; 3]),
        ("w +0.3", [0.0, 0.3, 0.0]),
        ("w −0.3", [0.0, -0.3, 0.0]),
        ("u −0.3 (descent)", [-0.3, 0.0, 0.0]),
        ("u +0.05 (climb)", [0.05, 0.0, 0.0]),
        ("u +0.3 (beyond the envelope)", [0.3, 0.0, 0.0]),
    ];
    let mut traces: Vec<(String, ClosedLoopRun)> = Vec::new();
    for (cm, cp) in [("Model 2", &m2), ("Model 1", &m1)] {
        for fb in Feedback::ALL {
            let c = design_hover(cp, &Weights::default(), fb, n)?;
            let list: &[(&str, [f64; 3])] = if cm == "Model 2" { &commands } else { &commands[..2] };
            for (label, refs) in list {
                let r = fly(&m2, &c, &Scenario { start: Some(start), ..Scenario::step(*refs, 5.0) })?;
                d.row(&[cm.into(), fb.name().into(), (*label).into(), tail(&r, period), saturated(&r)]);
                if cm == "Model 2" && *label == "w +0.3" {
                    traces.push((fb.name().to_string(), r));
                }
            }
        }
    }
    let amp = design_hover(&m2, &Weights::default(), Feedback::BeatMapAmplitude, n)?;
    let climbs =
        [("u +0.3 (climb)", [0.3, 0.0, 0.0]), ("u +0.5 (climb)", [0.5, 0.0, 0.0]), ("w +0.3", [0.0, 0.3, 0.0])];
    for (label, refs) in climbs {
        let r = fly(&m2, &amp, &Scenario { start: Some(start), ..Scenario::step(refs, 5.0) })?;
        let dphi =
            r.samples.last().and_then(|s| s.d_phi_m).map_or("–".into(), |v| crate::format::signed(v.to_degrees(), 2));
        let mut sat = saturated(&r);
        if r.amplitude_saturation.is_some_and(|s| s.first.is_some()) {
            sat += ", φ_m";
        }
        d.row(&[
            "Model 2".into(),
            format!("{} (φ_m {dphi}° at the end)", Feedback::BeatMapAmplitude.name()),
            label.into(),
            tail(&r, period),
            sat,
        ]);
    }
    d.line("");
    d.line(
        "Both beat-synchronous servos hold the nominal vehicle and follow every command inside the envelope with no",
    );
    d.line("control on its limit; a climb command beyond it saturates α_m at the lift peak and the vehicle climbs at");
    d.line(
        "the fastest steady climb, upright. The thesis's continuous servo cannot hold Model 2: the ripple drives α_m",
    );
    d.line(
        "onto its limit and the vehicle sinks. The Model 1 beat-synchronous controllers also hold Model 2. With the",
    );
    d.line("flap amplitude as a fourth control (`beat-map-amplitude`, φ_m held in 30°…70°), climbs of 0.3 and 0.5 m/s");
    d.line("are followed with a few degrees more amplitude: lift grows with the square of the stroke velocity.");
    d.line("");
    d.line("How far the flap amplitude extends the envelope (`hawkmoth study envelope`; wing masses by continuation,");
    d.line("the largest for which a hover orbit is found):");
    d.line("");
    d.header(&["φ_m (deg)", "exact hover α_m (deg)", "fastest climb (m/s)", "largest wing mass that hovers (mg)"]);
    let mut quiet0 = |_: &str| {};
    for r in hawkmoth::studies::robustness::amplitude_study(
        base,
        &hawkmoth_service::control_cmds::AMPLITUDES_DEG,
        &mut quiet0,
    )? {
        let o = |v: Option<f64>, p: usize| v.map_or("no hover".to_string(), |x| format!("{x:.p$}"));
        d.row(&[
            format!("{:.0}", r.phi_m_deg),
            o(r.hover_alpha_m_deg, 2),
            o(r.climb_speed, 3),
            o(r.max_wing_mass_mg, 1),
        ]);
    }
    d.line("");
    // Beat means of the written samples (10 per beat at the default decimation).
    let pts = |r: &ClosedLoopRun, i: usize| {
        hawkmoth_service::plot::beat_mean_line(&r.samples.iter().map(|s| (s.t, s.x[i])).collect::<Vec<_>>(), 10)
    };
    let panels: Vec<Panel> = ["u (climb, m/s)", "w (horizontal, m/s)"]
        .iter()
        .enumerate()
        .map(|(i, lab)| Panel {
            title: String::new(),
            x_label: "time (s)".into(),
            y_label: (*lab).into(),
            log_x: false,
            series: traces
                .iter()
                .map(|(name, r)| Series { colour: None, style: Style::Line, label: name.clone(), points: pts(r, i) })
                .collect(),
        })
        .collect();
    figures.push((
        "m2_horizontal_step.svg".to_string(),
        render_svg("Model 2, w command +0.3 m/s: beat means, deviation from hover", &panels)?,
    ));
    d.line("![Beat-mean response of Model 2 to a 0.3 m/s horizontal command](figures/m2_horizontal_step.svg)");
    d.line("");

    // Wing mass.
    d.line("### Wing mass (section 5.2 redone on the exact hover)");
    d.line("");
    let mut quiet = |_: &str| {};
    let wm = exact_wing_mass_study(base, &mut quiet)?;
    d.line(&format!(
        "Largest mass of one wing flown on the periodic Model 2, each run following a {} m/s horizontal step from the",
        wm.command[1]
    ));
    d.line(&format!(
        "exact hover. A hover orbit exists up to **{:.1} mg ({:.2} % of the body)**; Table 2.1's wing is {:.0} mg ({:.2} %). The thesis",
        wm.hover_exists_mg, wm.hover_exists_percent, wm.nominal_mg, wm.nominal_percent
    ));
    d.line(
        "reports its Model 1 controller tolerating about 6 % (chapter 5, section 5.2): on the exact orbit no stroke",
    );
    d.line("with the thesis's three controls hovers beyond the first figure, whatever the controller.");
    d.line("");
    d.header(&["controller designed on", "feedback", "largest wing mass (mg)", "% of body"]);
    for r in &wm.rows {
        d.row(&[
            format!("Model {}", if r.controller_model == Model::M1 { 1 } else { 2 }),
            r.feedback.name().into(),
            r.max_wing_mass_mg.map_or("fails with massless wings".into(), |v| format!("{v:.1}")),
            r.max_wing_mass_percent.map_or("–".into(), |v| format!("{v:.2}")),
        ]);
    }
    d.line("");
    d.line(
        "The bisection's upper end is the hover-existence limit, so a controller that reaches it flies every wing mass",
    );
    d.line("that can hover at all.");
    d.line("");

    // Speed.
    d.line("### Largest steps followed on the periodic Model 2 (section 5.1 redone)");
    d.line("");
    d.header(&[
        "feedback",
        "climb (m/s)",
        "descent (m/s)",
        "horizontal (m/s)",
        "envelope: climb / descent / horizontal (m/s)",
    ]);
    for fb in [Feedback::BeatMap, Feedback::BeatMean] {
        let s = exact_speed_study(base, Model::M2, fb, &m2_envelope, &mut quiet)?;
        let o = |v: Option<f64>| v.map_or("fails at 0.01".to_string(), |x| format!("{x:.3}"));
        d.row(&[
            fb.name().into(),
            o(s.climb),
            o(s.descent),
            o(s.horizontal),
            format!(
                "{:.3} / {:.3} / {:.3}",
                s.envelope.climb.speed, s.envelope.descent.speed, s.envelope.horizontal.speed
            ),
        ]);
    }
    d.line("");
    d.line("\"Followed\" is the studies' criterion (last-second beat mean within 10 % + 0.01 m/s of the command, the other");
    d.line(
        "outputs within 0.05, no control on a limit in that second), which is why the climb figure sits a little above",
    );
    d.line(
        "the envelope's edge: a run still climbing at 5 s, its controls off their limits, ends within the tolerance of",
    );
    d.line("a command the vehicle could not hold for ever. Horizontal steps");
    d.line("beyond the upright envelope are followed because the criterion lets the body tilt by up to 0.05 rad.");
    d.line("");

    // Floquet bandwidth.
    d.line("### How high may the bandwidth be? Closed-loop Floquet multipliers (sections 5.1, 5.5)");
    d.line("");
    d.line(
        "Designs of rising input crossover (the default weights with `R` scaled, matched on the averaged model), each",
    );
    d.line(
        "with the largest Floquet multiplier of its periodic closed loop at hover, per feedback kind (`hawkmoth study",
    );
    d.line("floquet`); \"none\" means the closed loop has no periodic orbit near hover. The averaged closed loop is stable at");
    d.line("every design.");
    d.line("");
    let grid = hawkmoth_service::control_cmds::floquet_crossovers();
    let mut fig = Vec::new();
    let mut lost = Vec::new();
    for (name, model) in [("1", Model::M1), ("2", Model::M2)] {
        let f = floquet_bandwidth(base, model, &grid, n, Coordinates::Velocity, &mut quiet)?;
        d.line(&format!("Model {name} (ω = {:.1} rad/s):", f.flapping_frequency));
        d.line("");
        d.header(&[
            "input ω_c (rad/s)",
            "T_o bandwidth (rad/s)",
            "continuous: largest μ",
            "beat-mean: largest μ",
            "beat-map: largest μ",
        ]);
        for p in &f.points {
            let r = |v: Option<f64>| v.map_or("none".to_string(), |x| format!("{x:.4}"));
            d.row(&[
                format!("{:.1}", p.input_crossover),
                p.output_bandwidth.map_or("–".into(), |b| format!("{b:.1}")),
                r(p.spectral_radius[0]),
                r(p.spectral_radius[1]),
                r(p.spectral_radius[2]),
            ]);
        }
        d.line("");
        let lim: Vec<String> = Feedback::ALL
            .iter()
            .enumerate()
            .map(|(k, fb)| match (f.max_stable_crossover[k], f.max_stable_bandwidth[k]) {
                (Some(c), Some(b)) => {
                    format!(
                        "{}: ω_c ≤ {c:.0} rad/s, T_o bandwidth {b:.1} rad/s = ω/{:.1}",
                        fb.name(),
                        f.flapping_frequency / b
                    )
                }
                _ => format!("{}: none stable", fb.name()),
            })
            .collect();
        d.line(&format!("Largest stable design, Model {name}: {}. Thesis: about 30 rad/s = ω/6.", lim.join("; ")));
        // Where the continuous servo's closed-loop orbit is lost: the last design with one, the first without.
        let last = f.points.iter().take_while(|p| p.spectral_radius[0].is_some_and(|r| r < 1.0)).last();
        let first = f.points.iter().find(|p| !p.spectral_radius[0].is_some_and(|r| r < 1.0));
        lost.push((last.map(|p| p.input_crossover), first.map(|p| p.input_crossover)));
        d.line("");
        fig.push(hawkmoth_service::control_cmds::floquet_panel(format!("Model {name}"), &f.points));
    }
    let o = |v: Option<f64>| v.map_or("–".to_string(), |x| format!("{x:.0}"));
    d.line(&format!(
        "The continuous servo's periodic closed loop is lost between input crossovers of {} and {} rad/s on Model 1; the",
        o(lost[0].0),
        o(lost[0].1)
    ));
    d.line(&format!(
        "time-domain bandwidth study above (averaged trim, a 0.1 m/s step, command limits) loses it between {} and {} rad/s:",
        o(time_domain.0),
        o(time_domain.1)
    ));
    d.line("two independent answers to one question, within the two grids. On Model 2 it is lost already between");
    d.line(&format!(
        "{} and {} rad/s: on the real vehicle the thesis's continuous design is limited to about the thesis's own figure.",
        o(lost[1].0),
        o(lost[1].1)
    ));
    d.line(
        "The beat-mean servo becomes unstable at high crossover on both models (its window delays the feedback); the",
    );
    d.line("beat-map servo's design is exact on the sampled system, so no design of this family destabilises it. Its");
    d.line("T_o bandwidth saturates near ω/4.4 like every design here.");
    d.line("");
    figures.push((
        "floquet_bandwidth.svg".to_string(),
        render_svg("Largest closed-loop Floquet multiplier at hover (a gap: no closed-loop orbit)", &fig)?,
    ));
    d.line("![Closed-loop Floquet multipliers against crossover](figures/floquet_bandwidth.svg)");
    d.line("");
    Ok(figures)
}
