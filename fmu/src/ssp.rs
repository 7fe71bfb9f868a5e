//! `HawkmothLoop.ssp`: the plant and controller FMUs (FMI 2.0) as one system, in the System Structure and
//! Parameterization standard (SSP 1.0): both FMUs under `resources/`, the seven connections (body state to
//! the controller, commands to the plant), their configuration as parameter bindings, a default experiment
//! and the fixed communication step that libcosim's master reads (the Open Simulation Platform annotation).
//! Generated from the variable tables, like the model descriptions.

use crate::variables::{Causality, ModelKind};

/// Communication step (s): a whole number of the 1/3000 s RK4 grid and of libcosim's nanoseconds.
pub const STEP: f64 = 1e-3;
/// Default experiment: a horizontal step of this size (m/s), flown for [`STOP`] seconds.
pub const W_REF: f64 = 0.3;
/// Default stop time (s).
pub const STOP: f64 = 5.0;

/// `(from component, output, to component, input)`.
pub fn connections() -> Vec<(&'static str, String, &'static str, String)> {
    let mut c: Vec<_> =
        ["u", "w", "theta", "q"].iter().map(|n| ("plant", n.to_string(), "controller", n.to_string())).collect();
    c.extend(
        ["phi_0", "alpha_m", "alpha_0"].iter().map(|n| ("controller", format!("cmd_d_{n}"), "plant", format!("d_{n}"))),
    );
    c
}

/// Parameter bindings of each component: the real vehicle (Model 2) and its beat-map servo, and the step
/// command of the default experiment.
fn bindings(component: &str) -> Vec<(&'static str, &'static str, f64)> {
    match component {
        "plant" => vec![("model", "Integer", 2.0), ("trim", "Integer", 2.0)],
        _ => vec![
            ("model", "Integer", 2.0),
            ("trim", "Integer", 2.0),
            ("feedback", "Integer", 3.0),
            ("w_ref", "Real", W_REF),
        ],
    }
}

fn component(name: &str, kind: ModelKind) -> String {
    let id = kind.identifier();
    let vars = kind.variables();
    let used: Vec<String> = connections()
        .iter()
        .flat_map(|(a, o, b, i)| [(*a == name).then(|| o.clone()), (*b == name).then(|| i.clone())])
        .flatten()
        .collect();
    let mut s = format!(
        "      <ssd:Component name=\"{name}\" type=\"application/x-fmu-sharedlibrary\" source=\"resources/{id}.fmu\">\n        <ssd:Connectors>\n"
    );
    for v in vars.iter().filter(|v| used.iter().any(|u| u == v.name)) {
        let kind = if v.causality == Causality::Output { "output" } else { "input" };
        s += &format!("          <ssd:Connector name=\"{}\" kind=\"{kind}\"><ssc:Real/></ssd:Connector>\n", v.name);
    }
    s += "        </ssd:Connectors>\n        <ssd:ParameterBindings>\n          <ssd:ParameterBinding>\n            <ssd:ParameterValues>\n";
    s += &format!(
        "              <ssv:ParameterSet version=\"1.0\" name=\"{name}\">\n                <ssv:Parameters>\n"
    );
    for (p, ty, v) in bindings(name) {
        s += &format!("                  <ssv:Parameter name=\"{p}\"><ssv:{ty} value=\"{v}\"/></ssv:Parameter>\n");
    }
    s += "                </ssv:Parameters>\n              </ssv:ParameterSet>\n            </ssd:ParameterValues>\n          </ssd:ParameterBinding>\n        </ssd:ParameterBindings>\n      </ssd:Component>\n";
    s
}

/// `SystemStructure.ssd`.
pub fn system_structure() -> String {
    let mut s = String::from(
        "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<ssd:SystemStructureDescription xmlns:ssd=\"http://ssp-standard.org/SSP1/SystemStructureDescription\" xmlns:ssc=\"http://ssp-standard.org/SSP1/SystemStructureCommon\" xmlns:ssv=\"http://ssp-standard.org/SSP1/SystemStructureParameterValues\" xmlns:osp=\"http://opensimulationplatform.com/SSP/OSPAnnotations\" version=\"1.0\" name=\"HawkmothLoop\">\n",
    );
    s += "  <ssd:System name=\"HawkmothLoop\" description=\"The hawkmoth (Model 2, 47 mg wings) flown by its beat-map LQ servo: plant and controller FMUs coupled at a 1 ms communication step\">\n    <ssd:Elements>\n";
    s += &component("plant", ModelKind::Plant);
    s += &component("controller", ModelKind::Controller);
    s += "    </ssd:Elements>\n    <ssd:Connections>\n";
    for (a, o, b, i) in connections() {
        s += &format!("      <ssd:Connection startElement=\"{a}\" startConnector=\"{o}\" endElement=\"{b}\" endConnector=\"{i}\"/>\n");
    }
    s += "    </ssd:Connections>\n    <ssd:Annotations>\n      <ssc:Annotation type=\"org.open-simulation-platform\">\n        <osp:SimulationInformation>\n";
    s += &format!("          <osp:FixedStepMaster description=\"FixedStepAlgorithm\" stepSize=\"{STEP}\"/>\n");
    s += "        </osp:SimulationInformation>\n      </ssc:Annotation>\n    </ssd:Annotations>\n  </ssd:System>\n";
    // libcosim reads its master's step from here (older versions from the system's annotation above).
    s += &format!("  <ssd:DefaultExperiment startTime=\"0.0\" stopTime=\"{STOP}\">\n    <ssd:Annotations>\n      <ssc:Annotation type=\"com.opensimulationplatform\">\n        <osp:Algorithm>\n          <osp:FixedStepAlgorithm baseStepSize=\"{STEP}\"/>\n        </osp:Algorithm>\n      </ssc:Annotation>\n    </ssd:Annotations>\n  </ssd:DefaultExperiment>\n</ssd:SystemStructureDescription>\n");
    s
}
