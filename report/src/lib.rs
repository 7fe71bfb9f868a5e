//! `hawkmoth-report` (`cargo xtask reproduce`): every number of the thesis's Tables 3.1, 3.2, 4.1–4.7 and eqs. 4.7, 4.8,
//! 4.10–4.16 beside ours, with the relative difference and, where it exceeds 5 %, the reason.
//!
//! The thesis's numbers are typed in once, from the thesis, *Modeling and Control of Flapping Wing Micro Aerial
//! Vehicles*, as data: `thesis.toml`, each table under its number.

use hawkmoth_service::support::CliError;

pub mod flight;
mod format;
use format::signed;
pub mod model3;
use hawkmoth::analysis::averaging::{Averaged, Coordinates, Order};
use hawkmoth::analysis::trim::{trim, trim_with, Trim, Unknowns};
use hawkmoth::model::dynamics::{Model, Plant};
use hawkmoth::model::params::Params;
use hawkmoth::studies::trade::{body_inertia_sweep, hinge_offset_sweep, TradePoint};
use hawkmoth::{
    analysis::linearize::{dc_svd, linearize, stroke_jacobian, StateSpace},
    analysis::numeric::Pole,
};
use nalgebra::SMatrix;

type Result<T> = std::result::Result<T, CliError>;

/// Relative differences above this get a reason.
const FLAG: f64 = 0.05;

/// The thesis's numbers ([`Thesis`]), read once from `thesis.toml`, which is compiled in (a test reads it).
static T: std::sync::LazyLock<Thesis> =
    std::sync::LazyLock::new(|| toml::from_str(include_str!("../thesis.toml")).expect("thesis.toml is valid (tested)"));

/// The thesis's published numbers the report compares against: `thesis.toml` says where each is from.
#[derive(Debug, serde::Deserialize)]
struct Thesis {
    eq_4_8: Linear,
    eq_4_15: Linear,
    eqs: Eqs,
    poles: Poles,
    table_4_6: Rows<(f64, String, String, String)>,
    table_4_7: Rows<(f64, f64, f64, f64)>,
    svd: Svd,
    table_5_1: DesignFamilies,
    closed_loop: ClosedLoop,
}

#[derive(Debug, serde::Deserialize)]
struct Linear {
    a: [[f64; 4]; 4],
    b: [[f64; 3]; 4],
}

#[derive(Debug, serde::Deserialize)]
struct Eqs {
    eq_4_7: [[f64; 6]; 3],
}

#[derive(Debug, serde::Deserialize)]
struct Poles {
    table_4_2: [(f64, f64); 4],
    table_3_2: [(f64, f64); 4],
    table_4_4: [(f64, f64); 4],
    table_4_5: [(f64, f64); 4],
}

#[derive(Debug, serde::Deserialize)]
struct Rows<R> {
    rows: Vec<R>,
}

#[derive(Debug, serde::Deserialize)]
struct Svd {
    hover_m1: [f64; 3],
    hover_m2: [f64; 3],
    forward: [(f64, [f64; 3]); 4],
}

#[derive(Debug, serde::Deserialize)]
struct DesignFamilies {
    m1: [(f64, f64, f64); 5],
    m2: [(f64, f64, f64); 5],
}

#[derive(Debug, serde::Deserialize)]
struct ClosedLoop {
    table_5_2: [(f64, f64); 7],
    table_5_3: [(f64, f64); 7],
}

struct Case {
    avg: Averaged,
    trim: Trim,
    ss: StateSpace,
}

fn case(params: Params, model: Model, order: Order) -> Result<Case> {
    let avg = Averaged::with_default_nodes(Plant::new(params, model)?, order);
    let trim = trim(&avg, 0.0)?;
    let ss = linearize(&avg, &trim);
    Ok(Case { avg, trim, ss })
}

fn variant(name: &str) -> Result<Params> {
    let mut p = Params::default();
    p.set(name, 0.0)?;
    Ok(p)
}

fn rel(ours: f64, thesis: f64) -> Option<f64> {
    (thesis != 0.0).then(|| (ours - thesis) / thesis.abs())
}

fn fmt_rel(r: Option<f64>) -> String {
    match r {
        Some(r) => format!("{} %", signed(100.0 * r, 1)),
        None => "—".to_string(),
    }
}

fn num(v: f64) -> String {
    if v == 0.0 {
        return "0".to_string();
    }
    let a = v.abs();
    if !(1e-3..1e5).contains(&a) {
        format!("{v:.3e}")
    } else if a >= 100.0 {
        format!("{v:.1}")
    } else if a >= 1.0 {
        format!("{v:.3}")
    } else {
        format!("{v:.4}")
    }
}

/// A reason for a large difference, or for an absolute difference where the thesis has zero.
fn reason(r: Option<f64>, thesis: f64, ours: f64, why: &str) -> String {
    let big = match r {
        Some(r) => r.abs() > FLAG,
        None => ours.abs() > 1e-6 && thesis == 0.0,
    };
    if big {
        why.to_string()
    } else {
        String::new()
    }
}

struct Doc(String);

impl Doc {
    fn line(&mut self, s: &str) {
        self.0.push_str(s);
        self.0.push('\n');
    }
    fn header(&mut self, cols: &[&str]) {
        self.line(&format!("| {} |", cols.join(" | ")));
        self.line(&format!("|{}|", cols.iter().map(|_| "---").collect::<Vec<_>>().join("|")));
    }
    fn row(&mut self, cells: &[String]) {
        self.line(&format!("| {} |", cells.join(" | ")));
    }
}

impl crate::flight::Lines for Doc {
    fn line(&mut self, s: &str) {
        Doc::line(self, s)
    }
    fn header(&mut self, cols: &[&str]) {
        Doc::header(self, cols)
    }
    fn row(&mut self, cols: &[String]) {
        Doc::row(self, cols)
    }
}

fn pole_rows(doc: &mut Doc, thesis: &[(f64, f64)], ours: &[Pole], why: &dyn Fn(usize) -> &'static str) {
    doc.header(&["pole", "thesis", "ours", "rel. diff (ω_n)", "damping thesis / ours", "why it differs"]);
    for (k, (&(re, im), p)) in thesis.iter().zip(ours.iter()).enumerate() {
        let t = Pole::new(re, im);
        let r = rel(p.wn, t.wn);
        doc.row(&[
            format!("{}", k + 1),
            format!("{} {:+}j", num(re), num(im)),
            format!("{} {}j", num(p.re), signed(p.im, 2)),
            fmt_rel(r),
            format!("{:.3} / {:.3}", t.damping, p.damping),
            reason(r, t.wn, p.wn, why(k)),
        ]);
    }
    doc.line("");
}

const WHY_STABILITY: &str = "see \"Why the derivatives differ\" below";

fn matrix_rows<const R: usize, const C: usize>(
    doc: &mut Doc,
    label: &str,
    thesis: &[[f64; C]; R],
    ours: &SMatrix<f64, R, C>,
    dropped: &SMatrix<f64, R, C>,
    names: (&[&str], &[&str]),
) {
    doc.header(&["entry", "thesis", "ours", "rel. diff", "ours, α̇ dropped", "rel. diff", "why it differs"]);
    for i in 0..R {
        for j in 0..C {
            let (t, o, d) = (thesis[i][j], ours[(i, j)], dropped[(i, j)]);
            if t == 0.0 && o.abs() < 1e-6 && d.abs() < 1e-6 {
                continue;
            }
            let (r1, r2) = (rel(o, t), rel(d, t));
            let why = if i == 2 {
                ""
            } else if label == "B" && j == 0 && i == 3 {
                "sign: eq. 4.8 has the opposite sign to eq. 4.15 and to ours; magnitude: see the α̇-dropped column"
            } else if label == "A" && i == 0 && j == 3 {
                "X_q vanishes by the fore-aft symmetry of hover (the decoupling of eq. 4.7); the thesis's small value breaks it"
            } else if label == "A" && i == 1 && j == 3 {
                "the body rate q in the wing velocity; see below"
            } else if label == "B" && i == 1 && j == 0 {
                "nonzero only with α̇ in the wing velocity: the α̇-dropped column has the thesis's zero"
            } else {
                WHY_STABILITY
            };
            doc.row(&[
                format!("{label}[{},{}] ({} / {})", i + 1, j + 1, names.0[i], names.1[j]),
                num(t),
                num(o),
                fmt_rel(r1),
                num(d),
                fmt_rel(r2),
                reason(r1, t, o, why),
            ]);
        }
    }
    doc.line("");
}

fn svd_rows(doc: &mut Doc, label: &str, thesis: &[f64; 3], ours: &[f64; 3], why: &str) {
    for k in 0..3 {
        let r = rel(ours[k], thesis[k]);
        doc.row(&[
            format!("{label} σ{}", k + 1),
            num(thesis[k]),
            num(ours[k]),
            fmt_rel(r),
            reason(r, thesis[k], ours[k], why),
        ]);
    }
}

/// The whole report, deterministic.
/// The report and its figures `(file name under figures/, SVG)`.
pub fn report() -> Result<(String, Vec<(String, String)>)> {
    let mut d = Doc(String::new());
    let base = Params::default();
    let m1 = case(base, Model::M1, Order::First)?;
    let m1_2 = case(base, Model::M1, Order::Second)?;
    let m2 = case(base, Model::M2, Order::First)?;
    let m1_nop = case(variant("pitch_rate_aero")?, Model::M1, Order::First)?;
    let m2_nop = case(variant("pitch_rate_aero")?, Model::M2, Order::First)?;
    let m1_noq = case(variant("body_rate_aero")?, Model::M1, Order::First)?;
    let mut both = variant("pitch_rate_aero")?;
    both.set("body_rate_aero", 0.0)?;
    let m1_none = case(both, Model::M1, Order::First)?;

    d.line("# Reproduction report");
    d.line("");
    d.line("Generated by `cargo xtask reproduce`; do not edit by hand. A test fails when");
    d.line("this file is stale. Thesis numbers are from the thesis, *Modeling and Control of Flapping Wing Micro Aerial Vehicles*; ours use the");
    d.line("defaults of Table 2.1 and the conventions of `docs/model.md` (ρ = 1.225 kg/m³, the wing pitch rate and");
    d.line("the body pitch rate both in the wing velocity of eq. 2.34, first-order averaging with 256 nodes per beat,");
    d.line("second order with 128). \"Rel. diff\" is (ours − thesis)/|thesis|; a reason is given where it exceeds");
    d.line("5 % or where the thesis has an exact zero and we do not. \"α̇ dropped\" is the same model with");
    d.line("`--param pitch_rate_aero=0`, which turns out to be much closer to what the thesis computed.");
    d.line("");

    // Trim.
    d.line("## Hover trim (Tables 4.1 and 4.3)");
    d.line("");
    d.line("`ω = 30 Hz`, `β = −90°`, `φ_m = 50°` held; `(φ₀, α_m, α₀)` solved from the averaged equilibrium.");
    d.line("");
    d.header(&["quantity", "thesis", "ours", "rel. diff", "ours, α̇ dropped", "why it differs"]);
    for (label, thesis, c, cn) in
        [("Model 1 α_m (deg), Table 4.1", 25.219, &m1, &m1_nop), ("Model 2 α_m (deg), Table 4.3", 27.17, &m2, &m2_nop)]
    {
        let ours = c.trim.controls[1].to_degrees();
        let r = rel(ours, thesis);
        d.row(&[
            label.into(),
            num(thesis),
            num(ours),
            fmt_rel(r),
            num(cn.trim.controls[1].to_degrees()),
            reason(r, thesis, ours, "—"),
        ]);
    }
    for (label, c) in [("Model 1", &m1), ("Model 2", &m2)] {
        d.row(&[
            format!("{label} φ₀, α₀ (deg)"),
            "0, 0".into(),
            format!("{:.1e}, {:.1e}", c.trim.controls[0].to_degrees(), c.trim.controls[2].to_degrees()),
            "—".into(),
            "—".into(),
            String::new(),
        ]);
    }
    let ours2 = m1_2.trim.controls.map(f64::to_degrees);
    d.row(&[
        "Model 1, second-order averaging: φ₀, α_m, α₀ (deg)".into(),
        "not given".into(),
        format!("{:.3}, {:.3}, {:.3}", ours2[0], ours2[1], ours2[2]),
        "—".into(),
        "—".into(),
        "the stroboscopic gauge's equilibrium (c₁ = 0 at mid-downstroke; all four averaged rows zero, the orbit's beat mean at hover), not symmetric in the half-strokes, so φ₀, α₀ are small but not 0".into(),
    ]);
    d.line("");

    let sn: &[&str] = &["u", "w", "θ", "q"];
    let cn: &[&str] = &["φ₀", "α_m", "α₀"];
    d.line("## Model 1 linear model, eq. 4.8");
    d.line("");
    matrix_rows(&mut d, "A", &T.eq_4_8.a, &m1.ss.a, &m1_nop.ss.a, (sn, sn));
    matrix_rows(&mut d, "B", &T.eq_4_8.b, &m1.ss.b, &m1_nop.ss.b, (sn, cn));
    d.line("## Model 2 linear model, eq. 4.15");
    d.line("");
    matrix_rows(&mut d, "A", &T.eq_4_15.a, &m2.ss.a, &m2_nop.ss.a, (sn, sn));
    matrix_rows(&mut d, "B", &T.eq_4_15.b, &m2.ss.b, &m2_nop.ss.b, (sn, cn));

    d.line("## Open-loop poles");
    d.line("");
    d.line("Poles are sorted by real part on both sides. The thesis's Tables 3.1 and 4.2 are identical.");
    d.line("");
    d.line("### Model 1, first-order averaging (Tables 3.1 and 4.2)");
    d.line("");
    pole_rows(&mut d, &T.poles.table_4_2, &m1.ss.poles()?, &|_| WHY_STABILITY);
    d.line("With α̇ dropped:");
    d.line("");
    pole_rows(&mut d, &T.poles.table_4_2, &m1_nop.ss.poles()?, &|_| WHY_STABILITY);
    d.line("### Model 1, second-order averaging (Table 3.2)");
    d.line("");
    d.line("Linearised about the stroboscopic gauge's equilibrium: its averaged state is the state at mid-downstroke");
    d.line(&format!(
        "(q = {:.2} rad/s there, `hawkmoth trim --model m1 --order 2`), free, with all four rows of the averaged",
        m1_2.trim.state[3]
    ));
    d.line("field zero and the beat mean of the orbit it stands for at hover.");
    d.line("");
    pole_rows(&mut d, &T.poles.table_3_2, &m1_2.ss.poles()?, &|_| {
        "as for first order; our second-order shift is smaller"
    });
    let p1 = m1.ss.poles()?;
    let p2 = m1_2.ss.poles()?;
    d.line("Shift from first to second order, thesis vs ours (ω_n of each pole):");
    d.line("");
    d.header(&["pole", "thesis shift", "our shift"]);
    for k in 0..4 {
        let t = rel(
            Pole::new(T.poles.table_3_2[k].0, T.poles.table_3_2[k].1).wn,
            Pole::new(T.poles.table_4_2[k].0, T.poles.table_4_2[k].1).wn,
        );
        d.row(&[format!("{}", k + 1), fmt_rel(t), fmt_rel(rel(p2[k].wn, p1[k].wn))]);
    }
    d.line("");
    d.line("### Model 2 (Table 4.4)");
    d.line("");
    pole_rows(&mut d, &T.poles.table_4_4, &m2.ss.poles()?, &|_| WHY_STABILITY);
    d.line("With α̇ dropped:");
    d.line("");
    pole_rows(&mut d, &T.poles.table_4_4, &m2_nop.ss.poles()?, &|_| WHY_STABILITY);

    // Stroke Jacobian.
    d.line("## Control derivatives with respect to the six stroke parameters, eq. 4.7");
    d.line("");
    d.line("Rows `[X, Z, M]`, columns `[ω, β, φ_m, φ₀, α_m, α₀]`. The thesis does not state its units and its values");
    d.line("are not in N/rad: its `X_αm = 0.2102` against `B[1,2] = 18 m/s²/rad` of eq. 4.8 implies a factor");
    d.line("0.01168 on the force rows and 0.00111 on the moment row. We give ours in SI (N or N m per rad, per rad/s");
    d.line("for ω) and compare the *pattern*: each entry divided by its row's largest entry.");
    d.line("");
    let jac = stroke_jacobian(&m1.avg, &m1.trim)?;
    let names6 = ["ω", "β", "φ_m", "φ₀", "α_m", "α₀"];
    let rows3 = ["X", "Z", "M"];
    d.header(&["entry", "thesis", "ours (SI)", "thesis / row max", "ours / row max", "why it differs"]);
    for i in 0..3 {
        let tmax = T.eqs.eq_4_7[i].iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let omax = jac.row(i).amax();
        for j in 0..6 {
            let (t, o) = (T.eqs.eq_4_7[i][j] / tmax, jac[(i, j)] / omax);
            let why = if (t - o).abs() > FLAG {
                match (i, j) {
                    (_, 0) => "ω enters as rad/s for us; the thesis's unit for ω (Hz?) is not stated",
                    (1, 3) => "nonzero only with α̇ in the wing velocity (as B[2,1] of eq. 4.8)",
                    (2, 1) => "the thesis's M_β = 0 contradicts its own Z_β ≠ 0 with the hinge above the C.G.: tilting the stroke tilts the lift, whose horizontal part acts at l₁",
                    (2, 3) => "normalised by the row maximum, which is M_α₀ for us and M_φ₀ for the thesis; see below",
                    (2, 5) => "M_α₀ is several times the thesis's (a moment of horizontal forces; see below)",
                    _ => WHY_STABILITY,
                }
            } else {
                ""
            };
            d.row(&[
                format!("∂{}/∂{}", rows3[i], names6[j]),
                num(T.eqs.eq_4_7[i][j]),
                num(jac[(i, j)]),
                format!("{t:+.3}"),
                format!("{o:+.3}"),
                why.to_string(),
            ]);
        }
    }
    d.line("");

    // SVD.
    d.line("## Singular values of the DC gain (eqs. 4.9–4.16)");
    d.line("");
    d.line("`G(0) = −C A⁻¹ B` (the thesis writes `C A⁻¹ B`, which only flips the signs of singular vectors, so only");
    d.line("σ are compared). Forward-flight points are trimmed with the body pitch free (`trim --free-pitch`): with");
    d.line("the body held vertical no trim exists above about 1.27 m/s (`α_m` runs into stall).");
    d.line("");
    d.header(&["case", "thesis", "ours", "rel. diff", "why it differs"]);
    let why_svd = "σ scale with B and A⁻¹, which differ as the derivatives do (see below)";
    svd_rows(&mut d, "Model 1 hover (4.10)", &T.svd.hover_m1, &dc_svd(&m1.ss)?.sigma, why_svd);
    svd_rows(&mut d, "Model 2 hover (4.16)", &T.svd.hover_m2, &dc_svd(&m2.ss)?.sigma, why_svd);
    for &(speed, thesis) in &T.svd.forward {
        let t = trim_with(&m1.avg, speed, Unknowns::PitchAndStroke)?;
        let ss = linearize(&m1.avg, &t);
        let label = format!("Model 1 at {speed} m/s (θ = {:.1}°)", t.state[2].to_degrees());
        svd_rows(
            &mut d,
            &label,
            &thesis,
            &dc_svd(&ss)?.sigma,
            "also a different forward-flight trim (the thesis does not give its trim)",
        );
    }
    d.line("");

    // Trade studies.
    d.line("## Hinge offset (Tables 4.5 and 4.6)");
    d.line("");
    d.line("Table 4.5 is labelled `l₁ = 120 mm`; the nominal `0.2846 L` is 11.98 mm, so this is read as 12.0 mm");
    d.line("(docs/model.md).");
    d.line("");
    let mut p12 = base;
    p12.set("hinge_offset", 0.012)?;
    let c12 = case(p12, Model::M1, Order::First)?;
    pole_rows(&mut d, &T.poles.table_4_5, &c12.ss.poles()?, &|_| WHY_STABILITY);
    d.line(
        "Table 4.6: the thesis's \"input ω_c\" is the largest input crossover at which its controller still stabilises",
    );
    d.line("the nonlinear model. Ours: the default design with `R` scaled to each crossover of 60, 80, …, 400 rad/s,");
    d.line(
        "flown on the time-periodic Model 1 (0.1 m/s step in `u`, 5 s); the largest that still follows, and its `T_o`",
    );
    d.line(
        "bandwidth. Its `q` amplitude is from closed-loop runs; beside it, our open-loop unstable pair and the largest",
    );
    d.line("`|q|` of the periodic model over the first three beats from the trim (the wing-beat ripple).");
    d.line("");
    let sweep = hinge_offset_sweep(base, Model::M1, hawkmoth::analysis::averaging::DEFAULT_NODES)?;
    let grid = [60.0, 80.0, 100.0, 120.0, 140.0, 160.0, 180.0, 200.0, 230.0, 260.0, 300.0, 350.0, 400.0];
    d.header(&[
        "fraction of l₁",
        "thesis input ω_c",
        "our largest input ω_c flown",
        "rel. diff",
        "thesis output ω_c",
        "our T_o bandwidth there",
        "thesis max q",
        "our open-loop unstable pair",
        "our max |q| (3 beats)",
        "why it differs",
    ]);
    for (row, p) in T.table_4_6.rows.iter().zip(sweep.iter()) {
        let mut pl = base;
        pl.vehicle.hinge_offset = base.vehicle.hinge_offset * row.0;
        let best = hawkmoth::studies::robustness::max_periodic_crossover(pl, Model::M1, &grid)?;
        let thesis: Option<f64> = row.1.parse().ok();
        let (ours, bw, r) = match best {
            Some((wc, bw)) => (format!("{wc:.0}"), opt(bw), thesis.and_then(|t| rel(wc, t))),
            None => ("below 60".into(), "—".into(), None),
        };
        let why = reason(
            r,
            1.0,
            0.0,
            "same trend (the limit rises as l₁ shrinks), lower level: our moment derivatives differ (see below); grid steps of 20–50 rad/s",
        );
        d.row(&[
            format!("{:.1}", row.0),
            row.1.clone(),
            ours,
            fmt_rel(r),
            row.2.clone(),
            bw,
            row.3.clone(),
            unstable(p),
            format!("{:.2}", p.max_abs_q_3_beats),
            why,
        ]);
    }
    d.line("");
    d.line("## Body inertia (Table 4.7)");
    d.line("");
    d.header(&["I_by (kg m²)", "thesis unstable pair", "ours", "rel. diff (ω_n)", "why it differs"]);
    let inertia = body_inertia_sweep(base, Model::M1, hawkmoth::analysis::averaging::DEFAULT_NODES)?;
    for (row, p) in T.table_4_7.rows.iter().zip(inertia.iter()) {
        let ours = p.poles.iter().find(|z| z.re > 0.0 && z.im > 0.0).copied();
        let (wn, r) = match ours {
            Some(z) => (z.wn, rel(z.wn, row.3)),
            None => (f64::NAN, None),
        };
        d.row(&[
            format!("{:.0e}", row.0),
            format!("{} ± {}j (ω_n {})", num(row.1), num(row.2), num(row.3)),
            unstable(p),
            fmt_rel(r),
            reason(r, row.3, wn, "pitch damping M_q (see below); the trend with I_by is the same"),
        ]);
    }
    d.line("");

    let time_domain = chapter5(&mut d, base)?;
    let figures = crate::flight::section(&mut d, base, time_domain)?;
    crate::model3::section(&mut d, &base)?;

    d.line("## Beyond the thesis: the exact periodic orbit (Floquet)");
    d.line("");
    d.line("`hawkmoth floquet`: the periodic orbit of the time-periodic model at the averaged hover trim's controls,");
    d.line("found by shooting, and its Floquet exponents `ln μ / T` beside the averaged model's poles. Averaging says");
    d.line("they agree as `1/ω → 0`.");
    d.line("");
    d.header(&[
        "model",
        "orbit beat-mean u (m/s)",
        "Floquet exponents",
        "averaged poles",
        "largest rel. diff (ω_n)",
        "orbit q ripple, peak to peak (rad/s)",
        "α_m for hover on the exact orbit (deg)",
        "averaged trim α_m (deg)",
        "thesis α_m (deg)",
    ]);
    for (name, c, thesis) in [("1", &m1, "25.219"), ("2", &m2, "27.17")] {
        let guess = c.avg.periodic_start(&c.trim.state, &c.trim.controls)?;
        let orbit = hawkmoth::analysis::floquet::periodic_orbit(c.avg.plant(), &c.trim.controls, &guess, 200)?;
        let pc = hawkmoth::analysis::beatmap::hover_from(c.avg.plant(), &c.avg, &c.trim, 200)?.controls;
        let poles = c.ss.poles()?;
        let worst = orbit
            .exponents
            .iter()
            .zip(poles.iter())
            .filter_map(|(f, a)| rel(f.wn, a.wn))
            .fold(0.0f64, |m, r| m.max(r.abs()));
        let list =
            |p: &[Pole]| p.iter().map(|z| format!("{:.2}{}j", z.re, signed(z.im, 2))).collect::<Vec<_>>().join(", ");
        d.row(&[
            name.into(),
            format!("{:.3}", orbit.beat_mean[0]),
            list(&orbit.exponents),
            list(&poles),
            format!("{:.1} %", 100.0 * worst),
            format!("{:.1}", orbit.q_ripple),
            format!("{:.3}", pc[1].to_degrees()),
            format!("{:.3}", c.trim.controls[1].to_degrees()),
            thesis.into(),
        ]);
    }
    d.line("");
    d.line(
        "For Model 1 the orbit stays at hover and its exponents are the averaged poles to a few per cent: first-order",
    );
    d.line("averaging is a good model of the periodic Model 1 (hover on the exact orbit needs 1° more α_m). For Model 2 the");
    d.line(
        "orbit at the eq. 3.12 trim descends, and hover on the exact orbit needs about 11° more α_m than the averaged",
    );
    d.line(
        "trim: first-order averaging misses the lift the rocking body loses (docs/model.md). `beatmap::exact_hover`",
    );
    d.line("solves the three conditions (beat-mean u = w = 0, θ = 90°) on the shooting solution.");
    d.line("");

    // Why.
    d.line("## Why the derivatives differ");
    d.line("");
    d.line("The same hover derivatives under the two velocity conventions the thesis leaves open:");
    d.line("");
    d.header(&["variant", "X_u", "Z_w", "M_w", "M_q", "X_αm", "Z_α₀", "M_φ₀", "M_α₀", "unstable pair"]);
    for (name, c) in [
        ("thesis, eq. 4.8", None),
        ("ours (α̇ and q in the wing velocity)", Some(&m1)),
        ("α̇ dropped", Some(&m1_nop)),
        ("q dropped", Some(&m1_noq)),
        ("α̇ and q dropped", Some(&m1_none)),
    ] {
        let (a, b, pair) = match c {
            Some(c) => (c.ss.a, c.ss.b, unstable_of(&c.ss.poles()?)),
            None => (as_matrix(&T.eq_4_8.a), as_matrix(&T.eq_4_8.b), "4.73 ± 9.81j".to_string()),
        };
        d.row(&[
            name.into(),
            num(a[(0, 0)]),
            num(a[(1, 1)]),
            num(a[(3, 1)]),
            num(a[(3, 3)]),
            num(b[(0, 1)]),
            num(b[(1, 2)]),
            num(b[(3, 0)]),
            num(b[(3, 2)]),
            pair,
        ]);
    }
    d.line("");
    let pct = |o: f64, t: f64| 100.0 * (o - t).abs() / t.abs();
    let (a0, b0) = (&m1_nop.ss.a, &m1_nop.ss.b);
    d.line(&format!(
        "- Dropping the wing pitch rate α̇ from the velocity of the centre of pressure (a quarter chord ahead of the pitch axis, \
         so the flip at stroke reversal moves it at metres per second) brings `Z_w` within {:.1} %, `Z_α₀` within {:.1} %, `|M_φ₀|` within \
         {:.1} %, `X_u` within {:.1} % and `X_αm` within {:.1} % of the thesis's, and makes `Z_φ₀` vanish as in eq. 4.8: the thesis \
         almost certainly computed without it. We keep it by default because eq. 2.34 includes it.",
        pct(a0[(1, 1)], T.eq_4_8.a[1][1]),
        pct(b0[(1, 2)], T.eq_4_8.b[1][2]),
        pct(b0[(3, 0)].abs(), T.eq_4_8.b[3][0]),
        pct(a0[(0, 0)], T.eq_4_8.a[0][0]),
        pct(b0[(0, 1)], T.eq_4_8.b[0][1]),
    ));
    d.line(&format!(
        "- The thesis's tiny `M_q = −0.308` is what remains when the body rate barely enters the wing velocity; with it \
         (eq. 2.34 as printed) the wings damp pitch {:.0} times more. We keep it: the thesis's own \
         equation includes it, and dropping it makes hover far more unstable (table above).",
        m1.ss.a[(3, 3)] / T.eq_4_8.a[3][3]
    ));
    let ratios = [
        m1.ss.a[(3, 1)] / T.eq_4_8.a[3][1],
        m1.ss.b[(3, 2)] / T.eq_4_8.b[3][2],
        a0[(3, 1)] / T.eq_4_8.a[3][1],
        b0[(3, 2)] / T.eq_4_8.b[3][2],
    ];
    let (lo, hi) = ratios.iter().fold((f64::MAX, f64::MIN), |(l, h), &r| (l.min(r), h.max(r)));
    d.line(&format!(
        "- `M_w` and `M_α₀` stay {lo:.1}–{hi:.1} times the thesis's in both variants. Both are moments of horizontal forces \
         acting at the hinge, `l₁` above the C.G.; a shorter arm would shrink them (Table 4.2 may have been computed with another hinge \
         offset), but no single arm reproduces them and `M_φ₀` together, so we do not tune one."
    ));
    let plain = Averaged::first(Plant::new(base, Model::M2)?).with_plain_mean();
    let tp = trim(&plain, 0.0)?;
    d.line(&format!(
        "- Model 2 is averaged as eq. 3.12 does: mass matrix and generalised forces separately. Averaging the full field \
         `M⁻¹F` instead gives `α_m` = {:.2}° instead of {:.2}°: the mean of the oscillating coupling `m14(t)` times the \
         frozen-state pitch acceleration acts as a spurious lift (docs/model.md).",
        tp.controls[1].to_degrees(),
        m2.trim.controls[1].to_degrees()
    ));
    let glance = at_a_glance(&m1, &m2, &m1_nop, &m2_nop)?;
    let at = d.0.find("## Hover trim").expect("the report has its trim section");
    d.0.insert_str(at, &glance);
    Ok((d.0, figures))
}

/// How many entries of a thesis matrix ours matches within 5 % (entries the thesis gives as nonzero).
/// A matrix the thesis prints, row by row, as ours are held.
fn as_matrix<const R: usize, const C: usize>(rows: &[[f64; C]; R]) -> SMatrix<f64, R, C> {
    SMatrix::from_fn(|i, j| rows[i][j])
}

fn within_5_percent<const R: usize, const C: usize>(
    thesis: &[[f64; C]; R],
    ours: &SMatrix<f64, R, C>,
) -> (usize, usize) {
    let pairs = (0..R).flat_map(|i| (0..C).map(move |j| (i, j))).map(|(i, j)| (thesis[i][j], ours[(i, j)]));
    let pairs = pairs.filter(|(t, _)| *t != 0.0);
    pairs.fold((0, 0), |(k, n), (t, o)| (k + usize::from(rel(o, t).is_some_and(|r| r.abs() <= 0.05)), n + 1))
}

/// The report's first table: the headline numbers beside the thesis's, each pointing to its section.
fn at_a_glance(m1: &Case, m2: &Case, m1_nop: &Case, m2_nop: &Case) -> Result<String> {
    let mut s = Doc(String::new());
    s.line("## At a glance");
    s.line("");
    s.header(&["what", "thesis", "ours", "agreement", "section"]);
    for (label, thesis, c, sec) in
        [("Model 1 hover α_m (deg)", 25.219, m1, "Hover trim"), ("Model 2 hover α_m (deg)", 27.17, m2, "Hover trim")]
    {
        let ours = c.trim.controls[1].to_degrees();
        s.row(&[label.into(), num(thesis), num(ours), fmt_rel(rel(ours, thesis)), sec.into()]);
    }
    let unstable = |c: &Case| -> Result<Pole> {
        Ok(c.ss.poles()?.into_iter().filter(|p| p.im > 0.0).fold(Pole::new(f64::MIN, 0.0), |a, p| {
            if p.re > a.re {
                p
            } else {
                a
            }
        }))
    };
    let (p, q) = (unstable(m1)?, Pole::new(T.poles.table_4_2[3].0, T.poles.table_4_2[3].1));
    s.row(&[
        "Model 1 unstable open-loop pair (Table 4.2)".into(),
        format!("{:.2} ± {:.2}j", q.re, q.im),
        format!("{:.2} ± {:.2}j", p.re, p.im),
        format!("ω_n {}", fmt_rel(rel(p.wn, q.wn))),
        "Open-loop poles".into(),
    ]);
    for (label, ours, dropped, sec) in [
        (
            "eq. 4.8 (Model 1): A and B entries within 5 %",
            (within_5_percent(&T.eq_4_8.a, &m1.ss.a), within_5_percent(&T.eq_4_8.b, &m1.ss.b)),
            (within_5_percent(&T.eq_4_8.a, &m1_nop.ss.a), within_5_percent(&T.eq_4_8.b, &m1_nop.ss.b)),
            "Model 1 linear model",
        ),
        (
            "eq. 4.15 (Model 2): A and B entries within 5 %",
            (within_5_percent(&T.eq_4_15.a, &m2.ss.a), within_5_percent(&T.eq_4_15.b, &m2.ss.b)),
            (within_5_percent(&T.eq_4_15.a, &m2_nop.ss.a), within_5_percent(&T.eq_4_15.b, &m2_nop.ss.b)),
            "Model 2 linear model",
        ),
    ] {
        let count = |((a, na), (b, nb)): ((usize, usize), (usize, usize))| format!("{} of {}", a + b, na + nb);
        s.row(&[
            label.into(),
            "—".into(),
            count(ours),
            format!("{} with α̇ dropped from the wing velocity", count(dropped)),
            format!("{sec}; Why the derivatives differ"),
        ]);
    }
    s.line("");
    s.line("Beyond the thesis, the real vehicle (Model 2, 47 mg wings) does not hover on its averaged trim: its exact");
    s.line(
        "periodic hover needs a larger α_m, and feedback synchronised to the wing beat flies it (section \"Flying the",
    );
    s.line("real vehicle\"). The thesis's three questions are answered on maps over wing mass and frequency in");
    s.line("`docs/validity.md`.");
    s.line("");
    Ok(s.0)
}

fn sorted_by_wn(mut p: Vec<Pole>) -> Vec<Pole> {
    p.sort_by(|a, b| b.wn.total_cmp(&a.wn).then(a.im.total_cmp(&b.im)));
    p
}

fn closed_loop_pole_rows(d: &mut Doc, thesis: &[(f64, f64)], ours: &[Pole], why: &str) {
    let t = sorted_by_wn(thesis.iter().map(|&(re, im)| Pole::new(re, im)).collect());
    let o = sorted_by_wn(ours.to_vec());
    d.header(&["pole (by ω_n)", "thesis", "ζ", "ours", "ζ", "rel. diff (ω_n)", "why it differs"]);
    for (k, (a, b)) in t.iter().zip(o.iter()).enumerate() {
        let r = rel(b.wn, a.wn);
        d.row(&[
            format!("{}", k + 1),
            format!("{} {:+}j", num(a.re), num(a.im)),
            format!("{:.3}", a.damping),
            format!("{} {}j", num(b.re), signed(b.im, 2)),
            format!("{:.3}", b.damping),
            fmt_rel(r),
            reason(r, a.wn, b.wn, why),
        ]);
    }
    d.line("");
}

fn opt(v: Option<f64>) -> String {
    v.map_or("none".into(), |x| format!("{x:.3}"))
}

/// Chapter 5's tables; returns where the time-domain bandwidth study loses the periodic Model 1 (the last
/// input crossover flown, the first not).
fn chapter5(d: &mut Doc, base: Params) -> Result<(Option<f64>, Option<f64>)> {
    use hawkmoth::control::design::{best_for_crossover, envelope_settling_time};
    use hawkmoth::control::loops::{input_crossover, settling_time};
    use hawkmoth::control::{design_servo, Weights};
    use hawkmoth::{
        studies::robustness::{bandwidth_study, speed_study, wing_mass_study},
        vehicle::spec::flown,
    };
    let f1 = flown(base, Model::M1)?;
    let f2 = flown(base, Model::M2)?;
    let w0 = Weights::default();
    d.line("## LQ-servo design families (Table 5.1)");
    d.line("");
    d.line("For each input crossover the thesis lists, the weight search (`hawkmoth lqr --crossover W`) returns the");
    d.line(
        "best-damped design that settles within 3.2 s. The shape is the thesis's: damping rises with crossover, and",
    );
    d.line("below about 30 rad/s no design reaches ζ ≥ 0.5.");
    d.line("");
    d.line("What is optimised. The thesis maximised the minimum damping against the 2 % settling time of the step");
    d.line(
        "responses. That settling time jumps where a peak of a response crosses the 2 % band, so a search on it has",
    );
    d.line("no single answer: a local search returned min ζ 0.609 or 0.630 at 33.152 rad/s on Model 2 with the body");
    d.line("mass one unit in the last place apart. We maximise the minimum damping (capped at 1, ties going to the");
    d.line("faster slowest mode) with the envelope of the slowest closed-loop mode, `ln 50 / σ_min`, within 3.2 s:");
    d.line("an objective continuous in the weights, searched globally (the pitch and integrator weights on a 5⁴ grid");
    d.line("of powers of ten, then Nelder–Mead from the four best points and a final polish), with `R` scaled to the");
    d.line(
        "crossover to the last bits. The column \"min ζ, M_b −/+ 1 ulp\" is the search again with the body mass one",
    );
    d.line("unit in the last place below and above its value: the same digits (a test holds them for ±1 ulp and ±1e-9");
    d.line("changes of three parameters). \"T_s, envelope\" is the bound the search holds; \"T_s, step\" the step");
    d.line("responses' 2 % settling time of the design, on a 2 ms grid, to the digits it is stable to.");
    d.line("");
    d.header(&[
        "model",
        "L_u ω_c (rad/s)",
        "thesis min ζ",
        "our min ζ",
        "min ζ, M_b −/+ 1 ulp",
        "thesis T_s (s)",
        "our T_s, step (s)",
        "our T_s, envelope (s)",
        "why it differs",
    ]);
    // The same vehicle with the body mass one unit in the last place off, either way.
    let nudged = |model: Model, up: bool| {
        let mut p = base;
        // The neighbouring double of a positive finite number is one step of its bit pattern away.
        let bits = p.vehicle.body_mass.to_bits();
        p.vehicle.body_mass = f64::from_bits(if up { bits + 1 } else { bits - 1 });
        flown(p, model)
    };
    let (m1, m2) = (Model::M1, Model::M2);
    let ulp_off = [[nudged(m1, false)?, nudged(m1, true)?], [nudged(m2, false)?, nudged(m2, true)?]];
    for (model, rows, f, off) in [("1", &T.table_5_1.m1, &f1, &ulp_off[0]), ("2", &T.table_5_1.m2, &f2, &ulp_off[1])] {
        for &(z, ts, wc) in rows.iter() {
            let des = best_for_crossover(&f.linear, &w0, wc)?;
            let oz = des.min_damping();
            let [lo, hi] = [&off[0], &off[1]]
                .map(|g| best_for_crossover(&g.linear, &w0, wc).map(|d| format!("{:.3}", d.min_damping())));
            let spread = format!("{}, {}", lo?, hi?);
            let why = if (oz - z).abs() / z > FLAG {
                format!(
                    "plausibly our {:.0}× larger pitch damping M_q (see below); not isolated",
                    f1.linear.a[(3, 3)] / T.eq_4_8.a[3][3]
                )
            } else {
                String::new()
            };
            let step = settling_time(&des).map_or("none".into(), |t| format!("{t:.2}"));
            let envelope = format!("{:.3}", envelope_settling_time(&des));
            d.row(&[model.into(), num(wc), num(z), format!("{oz:.3}"), spread, num(ts), step, envelope, why]);
        }
    }
    d.line("");
    let c1 = design_servo(&f1.linear, &w0)?;
    d.line("## Closed-loop poles (Tables 5.2 and 5.3)");
    d.line("");
    d.line(&format!(
        "Our default design (`hawkmoth lqr`, Q = {:?}, R = {:?}) has an input crossover of {} rad/s, minimum damping {:.3}",
        w0.q,
        w0.r,
        opt(input_crossover(&c1)),
        c1.min_damping()
    ));
    d.line(&format!(
        "and a settling time of {} s; the thesis's chosen design crosses over at 48 rad/s.",
        opt(settling_time(&c1))
    ));
    d.line("");
    d.line("### Table 5.2: Model 1 controller on Model 1");
    d.line("");
    closed_loop_pole_rows(
        d,
        &T.closed_loop.table_5_2,
        &c1.closed_loop_poles,
        "different weights on a plant with more pitch damping",
    );
    d.line("### Table 5.3: the same gains on Model 2's linear plant");
    d.line("");
    let c12 = c1.transplant(&f2.linear)?;
    closed_loop_pole_rows(d, &T.closed_loop.table_5_3, &c12.closed_loop_poles, "as Table 5.2");
    d.line("## Table 5.4: designed on Model 2, flown on Model 1");
    d.line("");
    let c2 = best_for_crossover(&f2.linear, &w0, 28.4)?;
    let c21 = c2.transplant(&f1.linear)?;
    d.header(&["model", "thesis min ζ", "our min ζ", "thesis T_s", "our T_s", "thesis L_u ω_c", "our L_u ω_c"]);
    d.row(&[
        "II (designed)".into(),
        "0.454".into(),
        format!("{:.3}", c2.min_damping()),
        "3.014".into(),
        settling_time(&c2).map_or("none".into(), |t| format!("{t:.2}")),
        "28.4".into(),
        opt(input_crossover(&c2)),
    ]);
    d.row(&[
        "I (same gains)".into(),
        "0.568".into(),
        format!("{:.3}", c21.min_damping()),
        "3.14".into(),
        settling_time(&c21).map_or("none".into(), |t| format!("{t:.2}")),
        "32.4".into(),
        opt(input_crossover(&c21)),
    ]);
    d.line("");
    let [lo, hi] = [&ulp_off[1][0], &ulp_off[1][1]].map(|g| best_for_crossover(&g.linear, &w0, 28.4));
    d.line("The search, as in Table 5.1, gives the same design to the printed digits for the same vehicle: with the");
    d.line(&format!(
        "body mass one unit in the last place below and above its value it returns min ζ {:.3} and {:.3} on Model 2.",
        lo?.min_damping(),
        hi?.min_damping()
    ));
    d.line("");
    d.line("## Closed-loop studies (sections 5.1, 5.2, 5.5)");
    d.line("");
    d.line(
        "Each run is 5 s on the time-periodic model with the default Model 1 design; a run \"survives\" if it stays in",
    );
    d.line("the model's domain, its last-second wing-beat mean is within 10 % of the command, and no control is on a");
    d.line("limit in that second (`docs/model.md`).");
    d.line("`hawkmoth study speed|wing-mass|bandwidth` runs them.");
    d.line("");
    let mut quiet = |_: &str| {};
    let s1 = speed_study(base, &c1, Model::M1, &mut quiet)?;
    let s2 = speed_study(base, &c1, Model::M2, &mut quiet)?;
    let wm = wing_mass_study(base, &c1, &mut quiet)?;
    let bw = bandwidth_study(
        base,
        Model::M1,
        &hawkmoth_service::control_cmds::BANDWIDTH_CROSSOVERS,
        Coordinates::Velocity,
        &mut quiet,
    )?;
    d.header(&["study", "thesis", "ours", "why it differs"]);
    let ms = |v: Option<f64>| v.map_or("fails even at 0.01 m/s".to_string(), |x| format!("{x:.2} m/s"));
    d.row(&[
        "largest u step, Model 1 controller on Model 1".into(),
        "≈ 0.6 m/s".into(),
        ms(s1.max_u_step),
        "not traced to one cause; our hover derivatives differ (see below)".into(),
    ]);
    d.row(&[
        "largest w step, Model 1 controller on Model 1".into(),
        "≈ 0.6 m/s".into(),
        ms(s1.max_w_step),
        "as above".into(),
    ]);
    let t2 = f2.linear.operating_point;
    let orbit2 = hawkmoth::analysis::floquet::periodic_orbit(
        f2.avg.plant(),
        &t2.controls,
        &f2.avg.periodic_start(&t2.state, &t2.controls)?,
        200,
    )?;
    let m2why = format!(
        "the periodic Model 2 rocks with a pitch-rate ripple of {:.1} rad/s peak to peak (`hawkmoth floquet --model m2`) from the wings' fore-aft inertia; full-state feedback of that ripple saturates α_m (docs/model.md)",
        orbit2.q_ripple
    );
    d.row(&[
        "largest u step, Model 1 controller on Model 2".into(),
        "≈ 0.4 m/s".into(),
        ms(s2.max_u_step),
        m2why.clone(),
    ]);
    d.row(&["largest w step, Model 1 controller on Model 2".into(), "≈ 0.4 m/s".into(), ms(s2.max_w_step), m2why]);
    d.row(&[
        "wing mass (one wing, % of body) beyond which the Model 1 controller fails on Model 2".into(),
        "≈ 6 %".into(),
        wm.max_wing_mass_percent
            .map_or("fails with massless wings".into(), |x| format!("{x:.1} % (nominal {:.1} %)", wm.nominal_percent)),
        "same cause as the row above: Table 2.1's 3 % wings already rock the body too much".into(),
    ]);
    d.row(&[
        "largest T_o bandwidth at which the periodic model is still stabilised".into(),
        "≈ 30 rad/s (ω/6)".into(),
        bw.max_periodic_bandwidth.map_or("none".into(), |b| format!("{b:.1} rad/s (ω/{:.1})", bw.flapping_frequency / b)),
        format!(
            "same order; the T_o bandwidth of our designs levels off at {} rad/s however fast the input loop, and the periodic model is lost from an input crossover of {} rad/s on (table below)",
            opt(bw.points.iter().filter_map(|p| p.output_bandwidth).reduce(f64::max)),
            opt(bw.points.iter().find(|p| !p.periodic_ok).map(|p| p.input_crossover)),
        ),
    ]);
    d.line("");
    d.line("Bandwidth study, design by design (`R` of the default design scaled to each input crossover):");
    d.line("");
    d.header(&["input ω_c (rad/s)", "T_o bandwidth (rad/s)", "min ζ", "averaged model flies", "periodic model flies"]);
    for p in &bw.points {
        d.row(&[
            format!("{:.1}", p.input_crossover),
            opt(p.output_bandwidth),
            format!("{:.3}", p.min_damping),
            p.averaged_ok.to_string(),
            p.periodic_ok.to_string(),
        ]);
    }
    d.line("");
    let last = bw.points.iter().take_while(|p| p.periodic_ok).last().map(|p| p.input_crossover);
    let first = bw.points.iter().find(|p| !p.periodic_ok).map(|p| p.input_crossover);
    Ok((last, first))
}

fn unstable_of(poles: &[Pole]) -> String {
    poles
        .iter()
        .find(|z| z.re > 0.0 && z.im > 0.0)
        .map(|z| format!("{:.3} ± {:.3}j (ω_n {:.2})", z.re, z.im, z.wn))
        .unwrap_or_else(|| "none".into())
}

fn unstable(p: &TradePoint) -> String {
    unstable_of(&p.poles)
}

#[cfg(test)]
mod tests {
    #[test]
    fn the_thesis_tables_read_whole() {
        let t = &*super::T;
        assert_eq!((t.table_4_6.rows.len(), t.table_4_7.rows.len()), (11, 4));
        assert_eq!(t.eq_4_8.b[3], [1544.0, 0.0, 638.0]);
        assert_eq!(t.table_5_1.m2[1], (0.5264, 3.005, 33.152));
    }

    /// A number below the last printed digit prints without the sign its round-off gave it.
    #[test]
    fn a_signed_zero_prints_as_plus_zero() {
        use super::format::signed;
        assert_eq!(
            (signed(-4e-6, 4), signed(4e-6, 4), signed(-0.0, 0), signed(-0.4, 0)),
            ("+0.0000".into(), "+0.0000".into(), "+0".into(), "+0".into())
        );
        assert_eq!(
            (signed(-6e-5, 4), signed(-0.5001, 0), signed(1.25, 1)),
            ("-0.0001".into(), "-1".into(), "+1.2".into())
        );
    }
}
