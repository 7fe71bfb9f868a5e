//! `modelDescription.xml` for FMI 2.0 and 3.0, and `documentation/index.html`, generated from the
//! variable tables.

use crate::variables::{Causality, ModelKind, Type, Var, UNITS};
use std::fmt::Write;

/// FMI version.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Version {
    /// FMI 2.0.
    Fmi2,
    /// FMI 3.0.
    Fmi3,
}

fn esc(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;").replace('"', "&quot;")
}

fn num(v: f64) -> String {
    // Shortest representation that round-trips.
    format!("{v:?}")
}

fn display_unit(unit: &str) -> Option<&'static str> {
    UNITS.iter().find(|u| u.0 == unit).and_then(|u| u.2.map(|d| d.0))
}

fn units_xml(out: &mut String) {
    out.push_str("  <UnitDefinitions>\n");
    for (name, [kg, m, s, rad], disp) in UNITS {
        let mut base = String::new();
        for (k, v) in [("kg", kg), ("m", m), ("s", s), ("rad", rad)] {
            if *v != 0 {
                let _ = write!(base, " {k}=\"{v}\"");
            }
        }
        let _ = write!(out, "    <Unit name=\"{name}\">\n      <BaseUnit{base}/>\n");
        if let Some((d, f)) = disp {
            let _ = writeln!(out, "      <DisplayUnit name=\"{d}\" factor=\"{}\"/>", num(*f));
        }
        out.push_str("    </Unit>\n");
    }
    out.push_str("  </UnitDefinitions>\n");
}

fn header(kind: ModelKind, version: Version) -> String {
    let (v, token) = match version {
        Version::Fmi2 => ("2.0", "guid"),
        Version::Fmi3 => ("3.0", "instantiationToken"),
    };
    format!(
        "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<fmiModelDescription fmiVersion=\"{v}\" modelName=\"{id}\" {token}=\"{guid}\" description=\"{desc}\" generationTool=\"hawkmoth-fmu {ver}\" variableNamingConvention=\"flat\">\n",
        id = kind.identifier(),
        guid = kind.guid(),
        desc = esc(kind.description()),
        ver = env!("CARGO_PKG_VERSION"),
    )
}

fn causality(c: Causality) -> &'static str {
    match c {
        Causality::Parameter => "parameter",
        Causality::Input => "input",
        Causality::Output => "output",
        Causality::Local => "local",
    }
}

/// The XML of one model for one FMI version.
pub fn model_description(kind: ModelKind, version: Version) -> String {
    // Model exchange is offered by the FMUs whose table has state derivatives (the plants).
    let vars: Vec<Var> = kind.variables();
    let exchange = vars.iter().any(|v| v.derivative_of.is_some());
    let id = kind.identifier();
    // The plants (the FMUs with states) give exact directional derivatives, in both interfaces.
    let (dd2, dd3) = if exchange {
        (" providesDirectionalDerivative=\"true\"", " providesDirectionalDerivatives=\"true\"")
    } else {
        ("", "")
    };
    let mut x = header(kind, version);
    match version {
        Version::Fmi2 => {
            if exchange {
                let _ = writeln!(x, "  <ModelExchange modelIdentifier=\"{id}\" completedIntegratorStepNotNeeded=\"false\" canNotUseMemoryManagementFunctions=\"true\" canGetAndSetFMUstate=\"false\" canSerializeFMUstate=\"false\" providesDirectionalDerivative=\"true\"/>");
            }
            let _ = writeln!(x, "  <CoSimulation modelIdentifier=\"{id}\" canHandleVariableCommunicationStepSize=\"true\" canGetAndSetFMUstate=\"true\" canSerializeFMUstate=\"true\" canNotUseMemoryManagementFunctions=\"true\" canInterpolateInputs=\"false\" maxOutputDerivativeOrder=\"0\"{}/>", dd2);
        }
        Version::Fmi3 => {
            if exchange {
                let _ = writeln!(x, "  <ModelExchange modelIdentifier=\"{id}\" needsCompletedIntegratorStep=\"true\" canGetAndSetFMUState=\"false\" canSerializeFMUState=\"false\" providesDirectionalDerivatives=\"true\"/>");
            }
            let _ = writeln!(x, "  <CoSimulation modelIdentifier=\"{id}\" canHandleVariableCommunicationStepSize=\"true\" canGetAndSetFMUState=\"true\" canSerializeFMUState=\"true\" providesIntermediateUpdate=\"false\" canReturnEarlyAfterIntermediateUpdate=\"false\" hasEventMode=\"false\"{}/>", dd3);
        }
    }
    units_xml(&mut x);
    x.push_str("  <LogCategories>\n    <Category name=\"logStatusError\" description=\"errors\"/>\n    <Category name=\"logCalls\" description=\"debug messages\"/>\n  </LogCategories>\n");
    x.push_str("  <DefaultExperiment startTime=\"0\" stopTime=\"5\" stepSize=\"0.001\"/>\n");
    x.push_str("  <ModelVariables>\n");
    match version {
        Version::Fmi2 => {
            for v in &vars {
                // A derivative names its state by the state's 1-based position in this list.
                let of = v.derivative_of.and_then(|vr| vars.iter().position(|s| s.vr == vr)).map(|i| i + 1);
                fmi2_var(&mut x, v, of);
            }
        }
        Version::Fmi3 => {
            x.push_str("    <Float64 name=\"time\" valueReference=\"0\" causality=\"independent\" variability=\"continuous\" description=\"simulation time\"/>\n");
            for v in &vars {
                fmi3_var(&mut x, v);
            }
        }
    }
    x.push_str("  </ModelVariables>\n  <ModelStructure>\n");
    let outputs: Vec<(usize, &Var)> =
        vars.iter().enumerate().filter(|(_, v)| v.causality == Causality::Output).collect();
    match version {
        Version::Fmi2 => {
            x.push_str("    <Outputs>\n");
            for (i, _) in &outputs {
                let _ = writeln!(x, "      <Unknown index=\"{}\"/>", i + 1);
            }
            x.push_str("    </Outputs>\n");
            let ders: Vec<usize> =
                vars.iter().enumerate().filter(|(_, v)| v.derivative_of.is_some()).map(|(i, _)| i + 1).collect();
            if !ders.is_empty() {
                x.push_str("    <Derivatives>\n");
                for i in &ders {
                    let _ = writeln!(x, "      <Unknown index=\"{i}\"/>");
                }
                x.push_str("    </Derivatives>\n");
            }
            x.push_str("    <InitialUnknowns>\n");
            let mut initial: Vec<usize> = outputs.iter().map(|(i, _)| i + 1).chain(ders.iter().copied()).collect();
            initial.sort_unstable();
            for i in initial {
                let _ = writeln!(x, "      <Unknown index=\"{i}\"/>");
            }
            x.push_str("    </InitialUnknowns>\n");
        }
        Version::Fmi3 => {
            for (_, v) in &outputs {
                let _ = writeln!(x, "    <Output valueReference=\"{}\"/>", v.vr);
            }
            let ders: Vec<&Var> = vars.iter().filter(|v| v.derivative_of.is_some()).collect();
            for v in &ders {
                let _ = writeln!(x, "    <ContinuousStateDerivative valueReference=\"{}\"/>", v.vr);
            }
            for v in outputs.iter().map(|(_, v)| *v).chain(ders.iter().copied()) {
                let _ = writeln!(x, "    <InitialUnknown valueReference=\"{}\"/>", v.vr);
            }
        }
    }
    x.push_str("  </ModelStructure>\n</fmiModelDescription>\n");
    x
}

fn unit_attrs(v: &Var) -> String {
    match v.unit {
        Some(u) => match display_unit(u) {
            Some(d) => format!(" unit=\"{u}\" displayUnit=\"{d}\""),
            None => format!(" unit=\"{u}\""),
        },
        None => String::new(),
    }
}

fn fmi2_var(x: &mut String, v: &Var, derivative_of: Option<usize>) {
    let (variability, initial) = match v.causality {
        Causality::Parameter => ("fixed", " initial=\"exact\""),
        Causality::Input => ("continuous", ""),
        Causality::Output | Causality::Local => ("continuous", " initial=\"calculated\""),
    };
    let derivative = derivative_of.map(|i| format!(" derivative=\"{i}\"")).unwrap_or_default();
    let _ = writeln!(
        x,
        "    <ScalarVariable name=\"{}\" valueReference=\"{}\" description=\"{}\" causality=\"{}\" variability=\"{variability}\"{initial}>",
        v.name,
        v.vr,
        esc(v.description),
        causality(v.causality)
    );
    let start = v.start.map(|s| match v.ty {
        Type::Real => format!(" start=\"{}\"", num(s)),
        Type::Integer => format!(" start=\"{}\"", s as i64),
    });
    match v.ty {
        Type::Real => {
            let _ = writeln!(x, "      <Real{}{}{derivative}/>", start.unwrap_or_default(), unit_attrs(v));
        }
        Type::Integer => {
            let _ = writeln!(x, "      <Integer{}/>", start.unwrap_or_default());
        }
    }
    x.push_str("    </ScalarVariable>\n");
}

fn fmi3_var(x: &mut String, v: &Var) {
    let (tag, start) = match v.ty {
        Type::Real => ("Float64", v.start.map(|s| format!(" start=\"{}\"", num(s)))),
        Type::Integer => ("Int32", v.start.map(|s| format!(" start=\"{}\"", s as i64))),
    };
    let (variability, initial) = match v.causality {
        Causality::Parameter => ("fixed", " initial=\"exact\""),
        Causality::Input => (if v.ty == Type::Integer { "discrete" } else { "continuous" }, ""),
        Causality::Output | Causality::Local => ("continuous", " initial=\"calculated\""),
    };
    let unit = if v.ty == Type::Real { unit_attrs(v) } else { String::new() };
    let unit = unit + &v.derivative_of.map(|vr| format!(" derivative=\"{vr}\"")).unwrap_or_default();
    let _ = writeln!(
        x,
        "    <{tag} name=\"{}\" valueReference=\"{}\" description=\"{}\" causality=\"{}\" variability=\"{variability}\"{initial}{}{unit}/>",
        v.name,
        v.vr,
        esc(v.description),
        causality(v.causality),
        start.unwrap_or_default()
    );
}

/// `documentation/index.html`: what the model does and every variable.
pub fn documentation(kind: ModelKind) -> String {
    let mut h = format!(
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>{id}</title>\n<style>body{{font-family:sans-serif;max-width:60em;margin:2em auto}}td,th{{border-bottom:1px solid #ccc;padding:.2em .6em;text-align:left}}</style></head><body>\n<h1>{id}</h1>\n<p>{desc}.</p>\n<p>Generated by hawkmoth-fmu {ver} from the same variable table as modelDescription.xml. Units are SI, angles in radians (display unit degrees). Internally the time-periodic model is integrated with RK4 on a grid of <code>1/(frequency_hz·steps_per_beat)</code> seconds locked to the wing phase; a communication point between grid points returns the last grid point's values, and inputs are held from the communication point on.</p>\n<table><tr><th>name</th><th>value reference</th><th>causality</th><th>type</th><th>start</th><th>unit</th><th>description</th></tr>\n",
        id = kind.identifier(),
        desc = esc(kind.description()),
        ver = env!("CARGO_PKG_VERSION")
    );
    for v in kind.variables() {
        let _ = writeln!(
            h,
            "<tr><td>{}</td><td>{}</td><td>{}</td><td>{:?}</td><td>{}</td><td>{}</td><td>{}</td></tr>",
            v.name,
            v.vr,
            causality(v.causality),
            v.ty,
            v.start.map(num).unwrap_or_default(),
            v.unit.unwrap_or(""),
            esc(v.description)
        );
    }
    h.push_str("</table>\n</body></html>\n");
    h
}
