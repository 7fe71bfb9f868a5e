//! The FMI 3.0 C ABI (co-simulation). Every function of `fmi3Functions.h` is exported; model exchange,
//! scheduled execution, clocks and the types this model does not use refuse with a logged error.

#![allow(non_snake_case, non_camel_case_types, clippy::too_many_arguments, missing_docs)]

use crate::ffi::{self, cstr, status, unsupported, with, ERROR, OK};
use crate::instance::{ExchangeCall, Instance, Phase, Status};
use crate::variables::{ModelKind, Type};
use std::ffi::{c_char, c_int, c_void, CString};
use std::panic::catch_unwind;

pub type fmi3Instance = *mut c_void;
pub type fmi3FMUState = *mut c_void;
pub type fmi3Status = c_int;
pub type fmi3ValueReference = u32;

type LogMessage = unsafe extern "C" fn(*mut c_void, fmi3Status, *const c_char, *const c_char);

/// # Safety
/// The [FMI layers' contract](crate::ffi).
#[no_mangle]
pub unsafe extern "C" fn fmi3GetVersion() -> *const c_char {
    c"3.0".as_ptr()
}

/// # Safety
/// The [FMI layers' contract](crate::ffi).
#[no_mangle]
pub unsafe extern "C" fn fmi3SetDebugLogging(
    c: fmi3Instance,
    on: bool,
    _n: usize,
    _cats: *const *const c_char,
) -> fmi3Status {
    with(c, |i| {
        i.logging = on;
        OK
    })
}

fn instantiate(
    name: *const c_char,
    token: *const c_char,
    logging_on: bool,
    env: *mut c_void,
    log: Option<LogMessage>,
    exchange: bool,
) -> fmi3Instance {
    catch_unwind(|| {
        // SAFETY: NULL or NUL-terminated strings (the contract).
        let name = unsafe { cstr(name) }.unwrap_or_else(|| "hawkmoth".into());
        let env_addr = env as usize;
        let logger = move |s: Status, cat: &str, msg: &str| {
            if let Some(l) = log {
                let cat = CString::new(cat).unwrap_or_default();
                let msg = CString::new(msg.replace('\0', " ")).unwrap_or_default();
                // SAFETY: the importer's logger and environment, with NUL-terminated strings.
                unsafe { l(env_addr as *mut c_void, status(s), cat.as_ptr(), msg.as_ptr()) };
            }
        };
        // SAFETY: as above.
        let Some(token) = (unsafe { cstr(token) }) else {
            logger(Status::Error, "logStatusError", "instantiationToken is NULL");
            return std::ptr::null_mut();
        };
        let Some(kind) = ModelKind::ALL.into_iter().find(|k| k.guid() == token) else {
            logger(
                Status::Error,
                "logStatusError",
                &format!("instantiationToken {token} matches none of this binary's models"),
            );
            return std::ptr::null_mut();
        };
        if exchange && crate::variables::continuous_states(kind).is_empty() {
            logger(Status::Error, "logStatusError", "model exchange is offered by the plant FMUs only");
            return std::ptr::null_mut();
        }
        let mut inst = Instance::new(kind, &name, Box::new(logger));
        inst.logging = logging_on;
        inst.exchange = exchange;
        inst.fmi_version = 3;
        ffi::into_handle(inst)
    })
    .unwrap_or(std::ptr::null_mut())
}

/// # Safety
/// The [FMI layers' contract](crate::ffi).
#[no_mangle]
pub unsafe extern "C" fn fmi3InstantiateCoSimulation(
    name: *const c_char,
    token: *const c_char,
    _resources: *const c_char,
    _visible: bool,
    logging_on: bool,
    _event_mode_used: bool,
    _early_return_allowed: bool,
    _required: *const fmi3ValueReference,
    _n_required: usize,
    env: *mut c_void,
    log: Option<LogMessage>,
    _intermediate: *mut c_void,
) -> fmi3Instance {
    instantiate(name, token, logging_on, env, log, false)
}

/// # Safety
/// The [FMI layers' contract](crate::ffi).
#[no_mangle]
pub unsafe extern "C" fn fmi3InstantiateModelExchange(
    name: *const c_char,
    token: *const c_char,
    _resources: *const c_char,
    _visible: bool,
    logging_on: bool,
    env: *mut c_void,
    log: Option<LogMessage>,
) -> fmi3Instance {
    instantiate(name, token, logging_on, env, log, true)
}

/// # Safety
/// The [FMI layers' contract](crate::ffi).
#[no_mangle]
pub unsafe extern "C" fn fmi3InstantiateScheduledExecution(
    _name: *const c_char,
    _token: *const c_char,
    _resources: *const c_char,
    _visible: bool,
    _logging_on: bool,
    env: *mut c_void,
    log: Option<LogMessage>,
    _clock_update: *mut c_void,
    _lock: *mut c_void,
    _unlock: *mut c_void,
) -> fmi3Instance {
    refuse_instantiation(env, log, c"scheduled execution is not supported by this FMU")
}

/// Logs why an interface type is refused (there is no instance yet) and returns NULL.
fn refuse_instantiation(env: *mut c_void, log: Option<LogMessage>, why: &std::ffi::CStr) -> fmi3Instance {
    if let Some(l) = log {
        // SAFETY: the importer's logger and environment, with NUL-terminated strings.
        unsafe { l(env, ERROR, c"logStatusError".as_ptr(), why.as_ptr()) };
    }
    std::ptr::null_mut()
}

/// # Safety
/// The [FMI layers' contract](crate::ffi).
#[no_mangle]
pub unsafe extern "C" fn fmi3FreeInstance(c: fmi3Instance) {
    ffi::free_handle(c)
}

/// # Safety
/// The [FMI layers' contract](crate::ffi).
#[no_mangle]
pub unsafe extern "C" fn fmi3EnterInitializationMode(
    c: fmi3Instance,
    _tol_def: bool,
    _tol: f64,
    start: f64,
    _stop_def: bool,
    _stop: f64,
) -> fmi3Status {
    with(c, |i| {
        let s = i.setup(start);
        if s != Status::Ok {
            return status(s);
        }
        status(i.enter_initialization())
    })
}

/// # Safety
/// The [FMI layers' contract](crate::ffi).
#[no_mangle]
pub unsafe extern "C" fn fmi3ExitInitializationMode(c: fmi3Instance) -> fmi3Status {
    with(c, |i| status(i.exit_initialization()))
}

/// # Safety
/// The [FMI layers' contract](crate::ffi).
#[no_mangle]
pub unsafe extern "C" fn fmi3Terminate(c: fmi3Instance) -> fmi3Status {
    with(c, |i| status(i.terminate()))
}

/// # Safety
/// The [FMI layers' contract](crate::ffi).
#[no_mangle]
pub unsafe extern "C" fn fmi3Reset(c: fmi3Instance) -> fmi3Status {
    with(c, |i| status(i.reset()))
}

/// Float64 get: value reference 0 is the independent variable `time`.
/// # Safety
/// The [FMI layers' contract](crate::ffi).
#[no_mangle]
pub unsafe extern "C" fn fmi3GetFloat64(
    c: fmi3Instance,
    vr: *const fmi3ValueReference,
    nvr: usize,
    v: *mut f64,
    nv: usize,
) -> fmi3Status {
    ffi::get_values(c, vr, nvr, v, nv, Type::Real, true, |x| x)
}

/// # Safety
/// The [FMI layers' contract](crate::ffi).
#[no_mangle]
pub unsafe extern "C" fn fmi3SetFloat64(
    c: fmi3Instance,
    vr: *const fmi3ValueReference,
    nvr: usize,
    v: *const f64,
    nv: usize,
) -> fmi3Status {
    // SAFETY: `vr` holds `nvr` references or is NULL, which `slice` refuses.
    if unsafe { ffi::slice(vr, nvr) }.is_some_and(|r| r.contains(&0)) {
        return with(c, |i| status(i.error("time (value reference 0) is the independent variable and cannot be set")));
    }
    ffi::set_values(c, vr, nvr, v, nv, Type::Real, |x| x)
}

/// # Safety
/// The [FMI layers' contract](crate::ffi).
#[no_mangle]
pub unsafe extern "C" fn fmi3GetInt32(
    c: fmi3Instance,
    vr: *const fmi3ValueReference,
    nvr: usize,
    v: *mut i32,
    nv: usize,
) -> fmi3Status {
    ffi::get_values(c, vr, nvr, v, nv, Type::Integer, false, |x| x as i32)
}

/// # Safety
/// The [FMI layers' contract](crate::ffi).
#[no_mangle]
pub unsafe extern "C" fn fmi3SetInt32(
    c: fmi3Instance,
    vr: *const fmi3ValueReference,
    nvr: usize,
    v: *const i32,
    nv: usize,
) -> fmi3Status {
    ffi::set_values(c, vr, nvr, v, nv, Type::Integer, |x| x as f64)
}

/// Getters and setters of the types this model has no variables of: fine for zero references.
macro_rules! absent_type {
    ($get:ident, $set:ident, $t:ty, $name:literal) => {
        /// # Safety
        /// The [FMI layers' contract](crate::ffi).
        #[no_mangle]
        pub unsafe extern "C" fn $get(
            c: fmi3Instance,
            _vr: *const fmi3ValueReference,
            nvr: usize,
            _v: *mut $t,
            _nv: usize,
        ) -> fmi3Status {
            ffi::no_such_type(c, nvr, $name)
        }
        /// # Safety
        /// The [FMI layers' contract](crate::ffi).
        #[no_mangle]
        pub unsafe extern "C" fn $set(
            c: fmi3Instance,
            _vr: *const fmi3ValueReference,
            nvr: usize,
            _v: *const $t,
            _nv: usize,
        ) -> fmi3Status {
            ffi::no_such_type(c, nvr, $name)
        }
    };
}

absent_type!(fmi3GetFloat32, fmi3SetFloat32, f32, "Float32");
absent_type!(fmi3GetInt8, fmi3SetInt8, i8, "Int8");
absent_type!(fmi3GetUInt8, fmi3SetUInt8, u8, "UInt8");
absent_type!(fmi3GetInt16, fmi3SetInt16, i16, "Int16");
absent_type!(fmi3GetUInt16, fmi3SetUInt16, u16, "UInt16");
absent_type!(fmi3GetUInt32, fmi3SetUInt32, u32, "UInt32");
absent_type!(fmi3GetInt64, fmi3SetInt64, i64, "Int64");
absent_type!(fmi3GetUInt64, fmi3SetUInt64, u64, "UInt64");
absent_type!(fmi3GetBoolean, fmi3SetBoolean, bool, "Boolean");
absent_type!(fmi3GetString, fmi3SetString, *const c_char, "String");

/// # Safety
/// The [FMI layers' contract](crate::ffi).
#[no_mangle]
pub unsafe extern "C" fn fmi3GetBinary(
    c: fmi3Instance,
    _vr: *const fmi3ValueReference,
    nvr: usize,
    _sizes: *mut usize,
    _v: *mut *const u8,
    _nv: usize,
) -> fmi3Status {
    ffi::no_such_type(c, nvr, "Binary")
}

/// # Safety
/// The [FMI layers' contract](crate::ffi).
#[no_mangle]
pub unsafe extern "C" fn fmi3SetBinary(
    c: fmi3Instance,
    _vr: *const fmi3ValueReference,
    nvr: usize,
    _sizes: *const usize,
    _v: *const *const u8,
    _nv: usize,
) -> fmi3Status {
    ffi::no_such_type(c, nvr, "Binary")
}

/// # Safety
/// The [FMI layers' contract](crate::ffi).
#[no_mangle]
pub unsafe extern "C" fn fmi3GetClock(
    c: fmi3Instance,
    _vr: *const fmi3ValueReference,
    nvr: usize,
    _v: *mut bool,
) -> fmi3Status {
    ffi::no_such_type(c, nvr, "Clock")
}

/// # Safety
/// The [FMI layers' contract](crate::ffi).
#[no_mangle]
pub unsafe extern "C" fn fmi3SetClock(
    c: fmi3Instance,
    _vr: *const fmi3ValueReference,
    nvr: usize,
    _v: *const bool,
) -> fmi3Status {
    ffi::no_such_type(c, nvr, "Clock")
}

/// # Safety
/// The [FMI layers' contract](crate::ffi).
#[no_mangle]
pub unsafe extern "C" fn fmi3GetNumberOfVariableDependencies(
    c: fmi3Instance,
    _vr: fmi3ValueReference,
    _n: *mut usize,
) -> fmi3Status {
    unsupported(c, "fmi3GetNumberOfVariableDependencies")
}

/// # Safety
/// The [FMI layers' contract](crate::ffi).
#[no_mangle]
pub unsafe extern "C" fn fmi3GetVariableDependencies(
    c: fmi3Instance,
    _dep: fmi3ValueReference,
    _e: *mut usize,
    _i: *mut fmi3ValueReference,
    _ei: *mut usize,
    _k: *mut c_int,
    _n: usize,
) -> fmi3Status {
    unsupported(c, "fmi3GetVariableDependencies")
}

/// # Safety
/// The [FMI layers' contract](crate::ffi).
#[no_mangle]
pub unsafe extern "C" fn fmi3GetFMUState(c: fmi3Instance, state: *mut fmi3FMUState) -> fmi3Status {
    ffi::get_state(c, state)
}

/// # Safety
/// The [FMI layers' contract](crate::ffi).
#[no_mangle]
pub unsafe extern "C" fn fmi3SetFMUState(c: fmi3Instance, state: fmi3FMUState) -> fmi3Status {
    ffi::set_state(c, state)
}

/// # Safety
/// The [FMI layers' contract](crate::ffi).
#[no_mangle]
pub unsafe extern "C" fn fmi3FreeFMUState(c: fmi3Instance, state: *mut fmi3FMUState) -> fmi3Status {
    ffi::free_state(c, state)
}

/// # Safety
/// The [FMI layers' contract](crate::ffi).
#[no_mangle]
pub unsafe extern "C" fn fmi3SerializedFMUStateSize(
    c: fmi3Instance,
    state: fmi3FMUState,
    size: *mut usize,
) -> fmi3Status {
    ffi::serialized_size(c, state, size)
}

/// # Safety
/// The [FMI layers' contract](crate::ffi).
#[no_mangle]
pub unsafe extern "C" fn fmi3SerializeFMUState(
    c: fmi3Instance,
    state: fmi3FMUState,
    buf: *mut u8,
    size: usize,
) -> fmi3Status {
    ffi::serialize(c, state, buf, size)
}

/// # Safety
/// The [FMI layers' contract](crate::ffi).
#[no_mangle]
pub unsafe extern "C" fn fmi3DeserializeFMUState(
    c: fmi3Instance,
    buf: *const u8,
    size: usize,
    state: *mut fmi3FMUState,
) -> fmi3Status {
    ffi::deserialize(c, buf, size, state)
}

/// # Safety
/// The [FMI layers' contract](crate::ffi).
#[no_mangle]
pub unsafe extern "C" fn fmi3GetDirectionalDerivative(
    c: fmi3Instance,
    u: *const u32,
    nu: usize,
    k: *const u32,
    nk: usize,
    s: *const f64,
    ns: usize,
    sens: *mut f64,
    nsens: usize,
) -> fmi3Status {
    ffi::directional(c, u, nu, k, nk, s, ns, sens, nsens)
}

/// # Safety
/// The [FMI layers' contract](crate::ffi).
#[no_mangle]
pub unsafe extern "C" fn fmi3GetAdjointDerivative(
    c: fmi3Instance,
    _u: *const u32,
    _nu: usize,
    _k: *const u32,
    _nk: usize,
    _s: *const f64,
    _ns: usize,
    _sens: *mut f64,
    _nsens: usize,
) -> fmi3Status {
    unsupported(c, "fmi3GetAdjointDerivative")
}

macro_rules! refuse {
    ($($name:ident ( $($arg:ident : $t:ty),* )),* $(,)?) => {
        $(
            /// # Safety
            /// The [FMI layers' contract](crate::ffi).
            #[no_mangle]
            pub unsafe extern "C" fn $name(c: fmi3Instance $(, $arg: $t)*) -> fmi3Status {
                $(let _ = $arg;)*
                unsupported(c, stringify!($name))
            }
        )*
    };
}

refuse!(
    fmi3EnterConfigurationMode(),
    fmi3ExitConfigurationMode(),
    fmi3GetIntervalDecimal(_vr: *const u32, _n: usize, _i: *mut f64, _q: *mut c_int),
    fmi3GetIntervalFraction(_vr: *const u32, _n: usize, _counter: *mut u64, _r: *mut u64, _q: *mut c_int),
    fmi3GetShiftDecimal(_vr: *const u32, _n: usize, _s: *mut f64),
    fmi3GetShiftFraction(_vr: *const u32, _n: usize, _counter: *mut u64, _r: *mut u64),
    fmi3SetIntervalDecimal(_vr: *const u32, _n: usize, _i: *const f64),
    fmi3SetIntervalFraction(_vr: *const u32, _n: usize, _counter: *const u64, _r: *const u64),
    fmi3SetShiftDecimal(_vr: *const u32, _n: usize, _s: *const f64),
    fmi3SetShiftFraction(_vr: *const u32, _n: usize, _counter: *const u64, _r: *const u64),
    fmi3EvaluateDiscreteStates(),
    fmi3GetOutputDerivatives(_vr: *const u32, _n: usize, _o: *const i32, _v: *mut f64, _nv: usize),
    fmi3ActivateModelPartition(_vr: u32, _t: f64),
);

/// # Safety
/// The [FMI layers' contract](crate::ffi).
#[no_mangle]
pub unsafe extern "C" fn fmi3EnterStepMode(c: fmi3Instance) -> fmi3Status {
    with(c, |i| {
        if i.phase == Phase::StepMode {
            OK
        } else {
            status(i.error("fmi3EnterStepMode: only valid in step mode for this FMU (it has no event mode)"))
        }
    })
}

/// # Safety
/// The [FMI layers' contract](crate::ffi).
#[no_mangle]
pub unsafe extern "C" fn fmi3DoStep(
    c: fmi3Instance,
    t: f64,
    h: f64,
    _no_set_prior: bool,
    event_needed: *mut bool,
    terminate: *mut bool,
    early_return: *mut bool,
    last_time: *mut f64,
) -> fmi3Status {
    with(c, |i| {
        let s = i.do_step(t, h);
        // SAFETY: each out-pointer is NULL (skipped) or valid (the contract).
        unsafe {
            if !event_needed.is_null() {
                *event_needed = false;
            }
            if !terminate.is_null() {
                *terminate = false;
            }
            if !early_return.is_null() {
                *early_return = false;
            }
            if !last_time.is_null() {
                *last_time = i.time();
            }
        }
        status(s)
    })
}

/// Sets each non-NULL out-flag to `false`.
///
/// # Safety
/// Each pointer is NULL or valid (the contract).
unsafe fn all_false(flags: &[*mut bool]) {
    for &p in flags {
        if !p.is_null() {
            // SAFETY: non-NULL, a bool of the importer (the contract).
            unsafe { *p = false };
        }
    }
}

/// # Safety
/// The [FMI layers' contract](crate::ffi).
#[no_mangle]
pub unsafe extern "C" fn fmi3UpdateDiscreteStates(
    c: fmi3Instance,
    needed: *mut bool,
    terminate: *mut bool,
    nominals_changed: *mut bool,
    values_changed: *mut bool,
    next_defined: *mut bool,
    _next: *mut f64,
) -> fmi3Status {
    // No discrete states and no events: the wing beat is a smooth function of time.
    with(c, |i| {
        // SAFETY: NULL or valid out-pointers (the contract).
        unsafe { all_false(&[needed, terminate, nominals_changed, values_changed, next_defined]) };
        status(i.exchange_call("fmi3UpdateDiscreteStates", ExchangeCall::UpdateDiscreteStates))
    })
}

/// # Safety
/// The [FMI layers' contract](crate::ffi).
#[no_mangle]
pub unsafe extern "C" fn fmi3EnterEventMode(c: fmi3Instance) -> fmi3Status {
    with(c, |i| status(i.exchange_call("fmi3EnterEventMode", ExchangeCall::EnterEventMode)))
}

/// # Safety
/// The [FMI layers' contract](crate::ffi).
#[no_mangle]
pub unsafe extern "C" fn fmi3EnterContinuousTimeMode(c: fmi3Instance) -> fmi3Status {
    with(c, |i| status(i.exchange_call("fmi3EnterContinuousTimeMode", ExchangeCall::EnterContinuousTimeMode)))
}

/// # Safety
/// The [FMI layers' contract](crate::ffi).
#[no_mangle]
pub unsafe extern "C" fn fmi3CompletedIntegratorStep(
    c: fmi3Instance,
    _no_set: bool,
    event: *mut bool,
    terminate: *mut bool,
) -> fmi3Status {
    with(c, |i| {
        // SAFETY: NULL or valid out-pointers (the contract).
        unsafe { all_false(&[event, terminate]) };
        status(i.exchange_call("fmi3CompletedIntegratorStep", ExchangeCall::CompletedIntegratorStep))
    })
}

/// # Safety
/// The [FMI layers' contract](crate::ffi).
#[no_mangle]
pub unsafe extern "C" fn fmi3SetTime(c: fmi3Instance, t: f64) -> fmi3Status {
    with(c, |i| status(i.set_time(t)))
}

/// # Safety
/// The [FMI layers' contract](crate::ffi).
#[no_mangle]
pub unsafe extern "C" fn fmi3SetContinuousStates(c: fmi3Instance, x: *const f64, n: usize) -> fmi3Status {
    ffi::with_states(c, x, n, "fmi3SetContinuousStates", "continuousStates", |i, x| i.set_states(x))
}

/// # Safety
/// The [FMI layers' contract](crate::ffi).
#[no_mangle]
pub unsafe extern "C" fn fmi3GetContinuousStateDerivatives(c: fmi3Instance, dx: *mut f64, n: usize) -> fmi3Status {
    ffi::with_states_mut(c, dx, n, "fmi3GetContinuousStateDerivatives", "derivatives", |i, dx| i.derivatives(dx))
}

/// # Safety
/// The [FMI layers' contract](crate::ffi).
#[no_mangle]
pub unsafe extern "C" fn fmi3GetEventIndicators(c: fmi3Instance, _z: *mut f64, n: usize) -> fmi3Status {
    with(c, |i| {
        if n == 0 {
            status(i.exchange_call("fmi3GetEventIndicators", ExchangeCall::Query))
        } else {
            status(i.error(&format!("fmi3GetEventIndicators: this model has no event indicators, asked for {n}")))
        }
    })
}

/// # Safety
/// The [FMI layers' contract](crate::ffi).
#[no_mangle]
pub unsafe extern "C" fn fmi3GetContinuousStates(c: fmi3Instance, x: *mut f64, n: usize) -> fmi3Status {
    ffi::with_states_mut(c, x, n, "fmi3GetContinuousStates", "continuousStates", |i, x| i.get_states(x))
}

/// # Safety
/// The [FMI layers' contract](crate::ffi).
#[no_mangle]
pub unsafe extern "C" fn fmi3GetNominalsOfContinuousStates(c: fmi3Instance, x: *mut f64, n: usize) -> fmi3Status {
    const CALL: &str = "fmi3GetNominalsOfContinuousStates";
    ffi::with_states_mut(c, x, n, CALL, "nominals", |i, x| {
        x.fill(1.0);
        i.exchange_call(CALL, ExchangeCall::Query)
    })
}

/// # Safety
/// The [FMI layers' contract](crate::ffi).
#[no_mangle]
pub unsafe extern "C" fn fmi3GetNumberOfEventIndicators(c: fmi3Instance, n: *mut usize) -> fmi3Status {
    with(c, |i| {
        if n.is_null() {
            return status(i.error("fmi3GetNumberOfEventIndicators: nEventIndicators is NULL"));
        }
        // SAFETY: non-NULL (checked), a size_t of the importer.
        unsafe { *n = 0 };
        OK
    })
}

/// # Safety
/// The [FMI layers' contract](crate::ffi).
#[no_mangle]
pub unsafe extern "C" fn fmi3GetNumberOfContinuousStates(c: fmi3Instance, n: *mut usize) -> fmi3Status {
    with(c, |i| {
        if n.is_null() {
            return status(i.error("fmi3GetNumberOfContinuousStates: nContinuousStates is NULL"));
        }
        // SAFETY: non-NULL (checked), a size_t of the importer.
        unsafe { *n = crate::variables::continuous_states(i.kind).len() };
        OK
    })
}
