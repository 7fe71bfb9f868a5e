//! `hawkmoth map`: validity maps over wing mass × flapping frequency — where averaging holds, where wing
//! mass matters, and how fast the controller may be — from the exact periodic hover of Model 2.

use super::prelude::*;
use hawkmoth::studies::validity::{validity_map, MapGrid, ValidityMap};

/// The options of `hawkmoth map`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Override a parameter of the base vehicle, NAME=VALUE in SI units (degrees for names ending in _deg).
    /// Repeatable. The map then varies wing_mass and frequency_hz about it.
    #[arg(long = "param", value_name = "NAME=VALUE")]
    pub params: Vec<String>,
    /// Masses of one wing (mg), comma-separated [default: 0,10,20,30,47,60,80,100].
    #[arg(long, value_delimiter = ',', allow_negative_numbers = true, value_name = "MG,...")]
    pub wing_mass_mg: Vec<f64>,
    /// Flapping frequencies (Hz), comma-separated [default: 20,25,30,35,40,50,60,80,100,120].
    #[arg(long, value_delimiter = ',', allow_negative_numbers = true, value_name = "HZ,...")]
    pub frequency_hz: Vec<f64>,
    /// RK4 steps per wing beat of the periodic orbits.
    #[arg(long, default_value_t = 100)]
    pub steps_per_beat: usize,
    /// Worker threads [default: the machine's cores].
    #[arg(long)]
    pub threads: Option<usize>,
    /// Write every grid point as CSV to this file (`-` for standard output).
    #[arg(long)]
    pub csv: Option<PathBuf>,
    /// Write one map per quantity into this folder (it must exist), as `map_<quantity>.svg` or `.png`.
    #[arg(long)]
    pub plot_dir: Option<PathBuf>,
    /// The format of the `--plot-dir` maps.
    #[arg(long, value_enum, default_value_t = MapFormat::Svg, requires = "plot_dir")]
    pub plot_format: MapFormat,
    /// Print JSON (every grid point) instead of the tables.
    #[arg(long)]
    pub json: bool,
}

/// The file format of the maps.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum MapFormat {
    /// SVG (vector)
    Svg,
    /// PNG, rasterised by the program with the font it ships
    Png,
}

impl MapFormat {
    fn extension(self) -> &'static str {
        match self {
            MapFormat::Svg => "svg",
            MapFormat::Png => "png",
        }
    }
}

/// Runs `hawkmoth map`.
pub fn run(a: Args) -> Result<()> {
    crate::support::check_output_paths([a.csv.as_deref()])?;
    if let Some(d) = &a.plot_dir {
        if !d.is_dir() {
            return Err(CliError::File {
                path: hawkmoth::echo(&d.display().to_string()),
                error: "the plot folder does not exist".into(),
            });
        }
    }
    let base = hawkmoth::model::params::Params::with_overrides(&a.params)?;
    let mut grid = MapGrid::default_grid();
    if !a.wing_mass_mg.is_empty() {
        grid.wing_masses = a.wing_mass_mg.iter().map(|&mg| hawkmoth::studies::validity::mg_to_kg(mg)).collect();
    }
    if !a.frequency_hz.is_empty() {
        grid.frequencies_hz = a.frequency_hz.clone();
    }
    grid.steps_per_beat = a.steps_per_beat;
    for (name, v) in [("wing_mass_mg", &grid.wing_masses), ("frequency_hz", &grid.frequencies_hz)] {
        if v.windows(2).any(|w| w[0].partial_cmp(&w[1]) != Some(std::cmp::Ordering::Less)) {
            return Err(CliError::Input(hawkmoth::Error::Setting {
                name,
                expected: "the grid values must be given in increasing order without repeats",
            }));
        }
    }
    let threads = a.threads.unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    let t0 = std::time::Instant::now();
    let bar = crate::progress::bar((grid.wing_masses.len() * grid.frequencies_hz.len()) as u64, "grid points");
    let map = validity_map(base, &grid, threads, &|done, _| bar.set_position(done as u64))?;
    bar.finish_and_clear();
    if let Some(path) = &a.csv {
        write_csv(path, &map)?;
    }
    if let Some(dir) = &a.plot_dir {
        plots(dir, a.plot_format, &map)?;
    }
    if a.json {
        print_json(&map)
    } else {
        emit(&tables(&map, t0.elapsed().as_secs_f64()))
    }
}

/// The mapped quantities: JSON name, title, unit, decimals.
const QUANTITIES: [(&str, &str, usize); 9] = [
    ("exact_alpha_m_deg", "exact hover alpha_m of Model 2 (deg)", 1),
    ("first_order_error_deg", "first-order averaged trim minus exact, alpha_m (deg)", 2),
    ("second_order_error_deg", "second-order (beat-mean gauge) trim minus exact, alpha_m (deg)", 2),
    ("momentum_error_deg", "first-order trim in momentum coordinates minus exact, alpha_m (deg)", 2),
    ("m1_first_order_error_deg", "Model 1 (massless wings): first-order trim minus exact (deg)", 2),
    ("m1_m2_gap_deg", "exact hover alpha_m, Model 2 minus Model 1 (deg): the cost of neglecting wing mass", 2),
    ("growth_rate_error", "averaged minus Floquet open-loop growth rate, largest real part (1/s)", 1),
    ("omega_over_wn", "omega / omega_n of the averaged poles (Taha et al.: >= 100 for averaging)", 0),
    (
        "continuous_crossover_over_omega",
        "largest stable crossover / omega, continuous LQ servo (closed-loop Floquet)",
        3,
    ),
];

fn tables(map: &ValidityMap, seconds: f64) -> String {
    let g = &map.grid;
    let no_orbit = map.points.iter().filter(|p| p.no_orbit.is_some()).count();
    let mut s = format!(
        "validity map of Model 2: {} wing masses x {} frequencies ({} points, {} without a hover orbit), {:.1} s\n\
         (flap amplitude, body and planform held; rows: mass of one wing, columns: flapping frequency)\n",
        g.wing_masses.len(),
        g.frequencies_hz.len(),
        map.points.len(),
        no_orbit,
        seconds
    );
    for (name, title, digits) in QUANTITIES {
        s += &format!("\n{title}\n{:>10}", "mg \\ Hz");
        for f in &g.frequencies_hz {
            s += &format!("{f:>8}");
        }
        s += "\n";
        for (j, m) in g.wing_masses.iter().enumerate() {
            s += &format!("{:>10.0}", m * 1e6);
            for i in 0..g.frequencies_hz.len() {
                let p = &map.points[j * g.frequencies_hz.len() + i];
                s += &match p.quantity(name) {
                    Some(v) => format!("{v:>8.digits$}"),
                    None if p.no_orbit.is_some() => format!("{:>8}", "-"),
                    None => format!("{:>8}", "none"),
                };
            }
            s += "\n";
        }
    }
    s += "\n- : no hover orbit of Model 2; none: that trim or design has no solution (--json gives every number)";
    s
}

fn write_csv(path: &std::path::Path, map: &ValidityMap) -> Result<()> {
    let mut text = String::from("wing_mass_mg,wing_mass_percent,frequency_hz,hover_orbit");
    let names = hawkmoth::studies::validity::MapPoint::QUANTITIES;
    for n in names {
        text += &format!(",{n}");
    }
    text += ",max_stable_crossover_continuous,max_stable_crossover_beat_mean,max_stable_crossover_beat_map\n";
    for p in &map.points {
        text += &format!("{},{},{},{}", p.wing_mass * 1e6, p.wing_mass_percent, p.frequency_hz, p.no_orbit.is_none());
        let cell = |v: Option<f64>| v.map_or(String::new(), |v| v.to_string());
        for n in names {
            text += &format!(",{}", cell(p.quantity(n)));
        }
        for c in p.max_stable_crossover {
            text += &format!(",{}", cell(c));
        }
        text += "\n";
    }
    if path.as_os_str() == "-" {
        let mut out = std::io::stdout().lock();
        return Ok(out.write_all(text.as_bytes())?);
    }
    std::fs::write(path, text)
        .map_err(|e| CliError::File { path: hawkmoth::echo(&path.display().to_string()), error: e.to_string() })
}

fn plots(dir: &std::path::Path, format: MapFormat, map: &ValidityMap) -> Result<()> {
    let g = &map.grid;
    let nominal = hawkmoth::model::params::Params::default();
    let mg: Vec<f64> = g.wing_masses.iter().map(|m| m * 1e6).collect();
    let six_percent = 0.06 * map.body_mass * 1e6;
    for (name, title, digits) in QUANTITIES {
        let values: Vec<Option<f64>> = map.points.iter().map(|p| p.quantity(name)).collect();
        let mut contours = Vec::new();
        if name == "continuous_crossover_over_omega" {
            contours.push((1.0 / 6.0, "crossover = omega/6 (the thesis's rule of thumb)".to_string()));
        }
        if name == "omega_over_wn" {
            contours.push((100.0, "omega/omega_n = 100 (Taha et al.)".to_string()));
        }
        let map_plot = crate::plot::Heatmap {
            title: title.to_string(),
            x_label: "flapping frequency (Hz)".into(),
            y_label: "mass of one wing (mg)".into(),
            x_values: g.frequencies_hz.clone(),
            y_values: mg.clone(),
            values,
            missing: "-".into(),
            diverging: name.ends_with("error_deg") || name == "growth_rate_error" || name == "m1_m2_gap_deg",
            digits,
            marker: Some((
                nominal.stroke.frequency_hz,
                nominal.vehicle.wing_mass * 1e6,
                "the hawkmoth (30 Hz, 47 mg)".into(),
            )),
            hlines: vec![(six_percent, "wing mass 6 % of the body (the thesis's limit)".into())],
            contours,
        };
        crate::plot::write_heatmap(&dir.join(format!("map_{name}.{}", format.extension())), &map_plot)?;
    }
    Ok(())
}
