//! The FMI 2.0 C ABI (co-simulation). Model-exchange functions are exported and refuse.

#![allow(non_snake_case, non_camel_case_types, missing_docs)]

use crate::ffi::{self, cstr, no_such_type, status, unsupported, with, OK};
use crate::instance::{ExchangeCall, Instance, Status};
use crate::variables::{ModelKind, Type};
use std::ffi::{c_char, c_int, c_uint, c_void, CString};
use std::panic::catch_unwind;

pub type fmi2Component = *mut c_void;
pub type fmi2FMUstate = *mut c_void;
pub type fmi2Status = c_int;

type Logger = unsafe extern "C" fn(*mut c_void, *const c_char, fmi2Status, *const c_char, *const c_char, ...);

#[repr(C)]
pub struct fmi2CallbackFunctions {
    pub logger: Option<Logger>,
    pub allocate_memory: Option<unsafe extern "C" fn(usize, usize) -> *mut c_void>,
    pub free_memory: Option<unsafe extern "C" fn(*mut c_void)>,
    pub step_finished: Option<unsafe extern "C" fn(*mut c_void, fmi2Status)>,
    pub component_environment: *mut c_void,
}

/// # Safety
/// The [FMI layers' contract](crate::ffi).
#[no_mangle]
pub unsafe extern "C" fn fmi2GetTypesPlatform() -> *const c_char {
    c"default".as_ptr()
}

/// # Safety
/// The [FMI layers' contract](crate::ffi).
#[no_mangle]
pub unsafe extern "C" fn fmi2GetVersion() -> *const c_char {
    c"2.0".as_ptr()
}

/// # Safety
/// The [FMI layers' contract](crate::ffi).
#[no_mangle]
pub unsafe extern "C" fn fmi2SetDebugLogging(
    c: fmi2Component,
    on: c_int,
    _n: usize,
    _cats: *const *const c_char,
) -> fmi2Status {
    with(c, |i| {
        i.logging = on != 0;
        OK
    })
}

/// # Safety
/// The [FMI layers' contract](crate::ffi).
#[no_mangle]
pub unsafe extern "C" fn fmi2Instantiate(
    name: *const c_char,
    fmu_type: c_int,
    guid: *const c_char,
    _resources: *const c_char,
    functions: *const fmi2CallbackFunctions,
    _visible: c_int,
    logging_on: c_int,
) -> fmi2Component {
    catch_unwind(|| {
        let name = cstr(name).unwrap_or_else(|| "hawkmoth".into());
        let (logger, env) = if functions.is_null() {
            (None, std::ptr::null_mut())
        } else {
            // SAFETY: non-NULL (checked above) and valid for the instance's life (the contract).
            let f = unsafe { &*functions };
            (f.logger, f.component_environment)
        };
        let env_addr = env as usize;
        let iname = CString::new(name.clone()).unwrap_or_default();
        let log = move |s: Status, cat: &str, msg: &str| {
            if let Some(l) = logger {
                let cat = CString::new(cat).unwrap_or_default();
                let msg = CString::new(msg.replace('\0', " ")).unwrap_or_default();
                // SAFETY: the importer's logger with NUL-terminated strings that outlive the call.
                unsafe {
                    l(env_addr as *mut c_void, iname.as_ptr(), status(s), cat.as_ptr(), c"%s".as_ptr(), msg.as_ptr())
                };
            }
        };
        let fail = |why: &str| {
            log(Status::Error, "logStatusError", why);
            std::ptr::null_mut()
        };
        let Some(guid) = cstr(guid) else { return fail("fmuGUID is NULL") };
        let Some(kind) = ModelKind::ALL.into_iter().find(|k| k.guid() == guid) else {
            return fail(&format!("fmuGUID {guid} matches none of this binary's models (stale modelDescription.xml?)"));
        };
        let exchange = match fmu_type {
            1 => false,
            0 if !crate::variables::continuous_states(kind).is_empty() => true,
            0 => return fail("model exchange is offered by the plant FMUs only: use fmi2CoSimulation"),
            other => return fail(&format!("unknown fmuType {other}")),
        };
        let mut inst = Instance::new(kind, &name, Box::new(log));
        inst.logging = logging_on != 0;
        inst.exchange = exchange;
        inst.fmi_version = 2;
        ffi::into_handle(inst)
    })
    .unwrap_or(std::ptr::null_mut())
}

/// fmi2EventInfo: nothing ever happens (no events, no next event time).
#[repr(C)]
#[derive(Default)]
struct EventInfo {
    new_discrete_states_needed: c_int,
    terminate_simulation: c_int,
    nominals_of_continuous_states_changed: c_int,
    values_of_continuous_states_changed: c_int,
    next_event_time_defined: c_int,
    next_event_time: f64,
}

/// # Safety
/// The [FMI layers' contract](crate::ffi).
#[no_mangle]
pub unsafe extern "C" fn fmi2FreeInstance(c: fmi2Component) {
    ffi::free_handle(c)
}

/// # Safety
/// The [FMI layers' contract](crate::ffi).
#[no_mangle]
pub unsafe extern "C" fn fmi2SetupExperiment(
    c: fmi2Component,
    _tol_def: c_int,
    _tol: f64,
    start: f64,
    _stop_def: c_int,
    _stop: f64,
) -> fmi2Status {
    with(c, |i| status(i.setup(start)))
}

/// # Safety
/// The [FMI layers' contract](crate::ffi).
#[no_mangle]
pub unsafe extern "C" fn fmi2EnterInitializationMode(c: fmi2Component) -> fmi2Status {
    with(c, |i| status(i.enter_initialization()))
}

/// # Safety
/// The [FMI layers' contract](crate::ffi).
#[no_mangle]
pub unsafe extern "C" fn fmi2ExitInitializationMode(c: fmi2Component) -> fmi2Status {
    with(c, |i| status(i.exit_initialization()))
}

/// # Safety
/// The [FMI layers' contract](crate::ffi).
#[no_mangle]
pub unsafe extern "C" fn fmi2Terminate(c: fmi2Component) -> fmi2Status {
    with(c, |i| status(i.terminate()))
}

/// # Safety
/// The [FMI layers' contract](crate::ffi).
#[no_mangle]
pub unsafe extern "C" fn fmi2Reset(c: fmi2Component) -> fmi2Status {
    with(c, |i| status(i.reset()))
}

/// # Safety
/// The [FMI layers' contract](crate::ffi).
#[no_mangle]
pub unsafe extern "C" fn fmi2GetReal(c: fmi2Component, vr: *const c_uint, n: usize, v: *mut f64) -> fmi2Status {
    ffi::get_values(c, vr, n, v, n, Type::Real, false, |x| x)
}

/// # Safety
/// The [FMI layers' contract](crate::ffi).
#[no_mangle]
pub unsafe extern "C" fn fmi2GetInteger(c: fmi2Component, vr: *const c_uint, n: usize, v: *mut c_int) -> fmi2Status {
    ffi::get_values(c, vr, n, v, n, Type::Integer, false, |x| x as c_int)
}

/// # Safety
/// The [FMI layers' contract](crate::ffi).
#[no_mangle]
pub unsafe extern "C" fn fmi2GetBoolean(c: fmi2Component, _vr: *const c_uint, n: usize, _v: *mut c_int) -> fmi2Status {
    no_such_type(c, n, "Boolean")
}

/// # Safety
/// The [FMI layers' contract](crate::ffi).
#[no_mangle]
pub unsafe extern "C" fn fmi2GetString(
    c: fmi2Component,
    _vr: *const c_uint,
    n: usize,
    _v: *mut *const c_char,
) -> fmi2Status {
    no_such_type(c, n, "String")
}

/// # Safety
/// The [FMI layers' contract](crate::ffi).
#[no_mangle]
pub unsafe extern "C" fn fmi2SetReal(c: fmi2Component, vr: *const c_uint, n: usize, v: *const f64) -> fmi2Status {
    ffi::set_values(c, vr, n, v, n, Type::Real, |x| x)
}

/// # Safety
/// The [FMI layers' contract](crate::ffi).
#[no_mangle]
pub unsafe extern "C" fn fmi2SetInteger(c: fmi2Component, vr: *const c_uint, n: usize, v: *const c_int) -> fmi2Status {
    ffi::set_values(c, vr, n, v, n, Type::Integer, |x| x as f64)
}

/// # Safety
/// The [FMI layers' contract](crate::ffi).
#[no_mangle]
pub unsafe extern "C" fn fmi2SetBoolean(
    c: fmi2Component,
    _vr: *const c_uint,
    n: usize,
    _v: *const c_int,
) -> fmi2Status {
    no_such_type(c, n, "Boolean")
}

/// # Safety
/// The [FMI layers' contract](crate::ffi).
#[no_mangle]
pub unsafe extern "C" fn fmi2SetString(
    c: fmi2Component,
    _vr: *const c_uint,
    n: usize,
    _v: *const *const c_char,
) -> fmi2Status {
    no_such_type(c, n, "String")
}

/// # Safety
/// The [FMI layers' contract](crate::ffi).
#[no_mangle]
pub unsafe extern "C" fn fmi2GetFMUstate(c: fmi2Component, state: *mut fmi2FMUstate) -> fmi2Status {
    ffi::get_state(c, state)
}

/// # Safety
/// The [FMI layers' contract](crate::ffi).
#[no_mangle]
pub unsafe extern "C" fn fmi2SetFMUstate(c: fmi2Component, state: fmi2FMUstate) -> fmi2Status {
    ffi::set_state(c, state)
}

/// # Safety
/// The [FMI layers' contract](crate::ffi).
#[no_mangle]
pub unsafe extern "C" fn fmi2FreeFMUstate(c: fmi2Component, state: *mut fmi2FMUstate) -> fmi2Status {
    ffi::free_state(c, state)
}

/// # Safety
/// The [FMI layers' contract](crate::ffi).
#[no_mangle]
pub unsafe extern "C" fn fmi2SerializedFMUstateSize(
    c: fmi2Component,
    state: fmi2FMUstate,
    size: *mut usize,
) -> fmi2Status {
    ffi::serialized_size(c, state, size)
}

/// # Safety
/// The [FMI layers' contract](crate::ffi).
#[no_mangle]
pub unsafe extern "C" fn fmi2SerializeFMUstate(
    c: fmi2Component,
    state: fmi2FMUstate,
    buf: *mut u8,
    size: usize,
) -> fmi2Status {
    ffi::serialize(c, state, buf, size)
}

/// # Safety
/// The [FMI layers' contract](crate::ffi).
#[no_mangle]
pub unsafe extern "C" fn fmi2DeSerializeFMUstate(
    c: fmi2Component,
    buf: *const u8,
    size: usize,
    state: *mut fmi2FMUstate,
) -> fmi2Status {
    ffi::deserialize(c, buf, size, state)
}

/// # Safety
/// The [FMI layers' contract](crate::ffi).
#[no_mangle]
pub unsafe extern "C" fn fmi2GetDirectionalDerivative(
    c: fmi2Component,
    u: *const c_uint,
    nu: usize,
    k: *const c_uint,
    nk: usize,
    dk: *const f64,
    du: *mut f64,
) -> fmi2Status {
    ffi::directional(c, u, nu, k, nk, dk, nk, du, nu)
}

/// # Safety
/// The [FMI layers' contract](crate::ffi).
#[no_mangle]
pub unsafe extern "C" fn fmi2EnterEventMode(c: fmi2Component) -> fmi2Status {
    // No events: the wing beat is a smooth function of time.
    with(c, |i| status(i.exchange_call("fmi2EnterEventMode", ExchangeCall::EnterEventMode)))
}

/// # Safety
/// The [FMI layers' contract](crate::ffi).
#[no_mangle]
pub unsafe extern "C" fn fmi2NewDiscreteStates(c: fmi2Component, info: *mut c_void) -> fmi2Status {
    with(c, |i| {
        if info.is_null() {
            return status(i.error("fmi2NewDiscreteStates: eventInfo is NULL"));
        }
        let s = i.exchange_call("fmi2NewDiscreteStates", ExchangeCall::UpdateDiscreteStates);
        // SAFETY: non-NULL, an fmi2EventInfo of the importer (the contract).
        unsafe { *(info as *mut EventInfo) = EventInfo::default() };
        status(s)
    })
}

/// # Safety
/// The [FMI layers' contract](crate::ffi).
#[no_mangle]
pub unsafe extern "C" fn fmi2EnterContinuousTimeMode(c: fmi2Component) -> fmi2Status {
    with(c, |i| status(i.exchange_call("fmi2EnterContinuousTimeMode", ExchangeCall::EnterContinuousTimeMode)))
}

/// # Safety
/// The [FMI layers' contract](crate::ffi).
#[no_mangle]
pub unsafe extern "C" fn fmi2CompletedIntegratorStep(
    c: fmi2Component,
    _no_set: c_int,
    event: *mut c_int,
    term: *mut c_int,
) -> fmi2Status {
    with(c, |i| {
        for p in [event, term] {
            if !p.is_null() {
                // SAFETY: non-NULL, an fmi2Boolean of the importer (the contract).
                unsafe { *p = 0 };
            }
        }
        status(i.exchange_call("fmi2CompletedIntegratorStep", ExchangeCall::CompletedIntegratorStep))
    })
}

/// # Safety
/// The [FMI layers' contract](crate::ffi).
#[no_mangle]
pub unsafe extern "C" fn fmi2SetTime(c: fmi2Component, t: f64) -> fmi2Status {
    with(c, |i| status(i.set_time(t)))
}

/// # Safety
/// The [FMI layers' contract](crate::ffi).
#[no_mangle]
pub unsafe extern "C" fn fmi2SetContinuousStates(c: fmi2Component, x: *const f64, n: usize) -> fmi2Status {
    ffi::with_states(c, x, n, "fmi2SetContinuousStates", "x", |i, x| i.set_states(x))
}

/// # Safety
/// The [FMI layers' contract](crate::ffi).
#[no_mangle]
pub unsafe extern "C" fn fmi2GetDerivatives(c: fmi2Component, dx: *mut f64, n: usize) -> fmi2Status {
    ffi::with_states_mut(c, dx, n, "fmi2GetDerivatives", "derivatives", |i, dx| i.derivatives(dx))
}

/// # Safety
/// The [FMI layers' contract](crate::ffi).
#[no_mangle]
pub unsafe extern "C" fn fmi2GetEventIndicators(c: fmi2Component, _z: *mut f64, n: usize) -> fmi2Status {
    with(c, |i| {
        if n == 0 {
            status(i.exchange_call("fmi2GetEventIndicators", ExchangeCall::Query))
        } else {
            status(i.error(&format!("fmi2GetEventIndicators: this model has no event indicators, asked for {n}")))
        }
    })
}

/// # Safety
/// The [FMI layers' contract](crate::ffi).
#[no_mangle]
pub unsafe extern "C" fn fmi2GetContinuousStates(c: fmi2Component, x: *mut f64, n: usize) -> fmi2Status {
    ffi::with_states_mut(c, x, n, "fmi2GetContinuousStates", "x", |i, x| i.get_states(x))
}

/// # Safety
/// The [FMI layers' contract](crate::ffi).
#[no_mangle]
pub unsafe extern "C" fn fmi2GetNominalsOfContinuousStates(c: fmi2Component, x: *mut f64, n: usize) -> fmi2Status {
    const CALL: &str = "fmi2GetNominalsOfContinuousStates";
    ffi::with_states_mut(c, x, n, CALL, "x_nominal", |i, x| {
        let s = i.exchange_call(CALL, ExchangeCall::Query);
        x.fill(1.0);
        s
    })
}

/// # Safety
/// The [FMI layers' contract](crate::ffi).
#[no_mangle]
pub unsafe extern "C" fn fmi2SetRealInputDerivatives(
    c: fmi2Component,
    _vr: *const c_uint,
    _n: usize,
    _o: *const c_int,
    _v: *const f64,
) -> fmi2Status {
    unsupported(c, "fmi2SetRealInputDerivatives")
}

/// # Safety
/// The [FMI layers' contract](crate::ffi).
#[no_mangle]
pub unsafe extern "C" fn fmi2GetRealOutputDerivatives(
    c: fmi2Component,
    _vr: *const c_uint,
    _n: usize,
    _o: *const c_int,
    _v: *mut f64,
) -> fmi2Status {
    unsupported(c, "fmi2GetRealOutputDerivatives")
}

/// # Safety
/// The [FMI layers' contract](crate::ffi).
#[no_mangle]
pub unsafe extern "C" fn fmi2DoStep(c: fmi2Component, t: f64, h: f64, _no_set_prior: c_int) -> fmi2Status {
    with(c, |i| status(i.do_step(t, h)))
}

/// # Safety
/// The [FMI layers' contract](crate::ffi).
#[no_mangle]
pub unsafe extern "C" fn fmi2CancelStep(c: fmi2Component) -> fmi2Status {
    unsupported(c, "fmi2CancelStep (steps are synchronous)")
}

/// # Safety
/// The [FMI layers' contract](crate::ffi).
#[no_mangle]
pub unsafe extern "C" fn fmi2GetStatus(c: fmi2Component, _kind: c_int, _v: *mut fmi2Status) -> fmi2Status {
    unsupported(c, "fmi2GetStatus (steps are synchronous)")
}

/// # Safety
/// The [FMI layers' contract](crate::ffi).
#[no_mangle]
pub unsafe extern "C" fn fmi2GetRealStatus(c: fmi2Component, kind: c_int, v: *mut f64) -> fmi2Status {
    with(c, |i| {
        if kind != 2 || v.is_null() {
            return status(i.error("fmi2GetRealStatus supports only fmi2LastSuccessfulTime with a non-NULL value"));
        }
        // SAFETY: `v` checked non-NULL above.
        unsafe { *v = i.time() };
        OK
    })
}

/// # Safety
/// The [FMI layers' contract](crate::ffi).
#[no_mangle]
pub unsafe extern "C" fn fmi2GetIntegerStatus(c: fmi2Component, _kind: c_int, _v: *mut c_int) -> fmi2Status {
    unsupported(c, "fmi2GetIntegerStatus")
}

/// # Safety
/// The [FMI layers' contract](crate::ffi).
#[no_mangle]
pub unsafe extern "C" fn fmi2GetBooleanStatus(c: fmi2Component, kind: c_int, v: *mut c_int) -> fmi2Status {
    with(c, |i| {
        if kind != 3 || v.is_null() {
            return status(i.error("fmi2GetBooleanStatus supports only fmi2Terminated with a non-NULL value"));
        }
        // SAFETY: `v` checked non-NULL above.
        unsafe { *v = 0 };
        OK
    })
}

/// # Safety
/// The [FMI layers' contract](crate::ffi).
#[no_mangle]
pub unsafe extern "C" fn fmi2GetStringStatus(c: fmi2Component, _kind: c_int, _v: *mut *const c_char) -> fmi2Status {
    unsupported(c, "fmi2GetStringStatus")
}
