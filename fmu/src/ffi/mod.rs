//! The C ABI of the FMUs, the only place with `unsafe`: the FMI 2.0 layer ([`fmi2`]), the FMI 3.0 layer
//! ([`fmi3`]), and what they share: the instance handle, panic-catching entry, pointer checks,
//! typed get/set loops and the FMU-state functions. Both versions use the same status codes
//! (OK 0, Warning 1, Error 3, Fatal 4).
//!
//! # Safety contract
//!
//! Every function here that takes raw pointers, and every exported FMI function built on them, relies on
//! what the FMI standard requires of the importer: an instance handle is NULL or one this library
//! returned and has not freed, used from one thread at a time; an FMU state is NULL or one this library
//! returned for that instance; an array argument is NULL (refused with an error) or points to at least the
//! number of elements its size argument gives; a string is NULL or NUL-terminated. NULL is always checked
//! and answered with an error status, never dereferenced.

pub mod fmi2;
pub mod fmi3;

use crate::instance::{Instance, Phase, Snapshot, Status};
use crate::variables::{Type, Vr};
use std::ffi::{c_char, c_int, c_void, CStr};
use std::panic::{catch_unwind, AssertUnwindSafe};

/// fmi2Status / fmi3Status.
pub type FmiStatus = c_int;
/// OK.
pub const OK: FmiStatus = 0;
/// Error.
pub const ERROR: FmiStatus = 3;
const WARNING: FmiStatus = 1;
const FATAL: FmiStatus = 4;

/// What an instance handle points to.
pub struct Comp {
    /// The instance.
    pub inst: Instance,
}

/// A new handle.
pub fn into_handle(inst: Instance) -> *mut c_void {
    Box::into_raw(Box::new(Comp { inst })) as *mut c_void
}

/// Frees a handle (NULL is fine).
///
/// # Safety
/// The [module's contract](self).
pub unsafe fn free_handle(c: *mut c_void) {
    if !c.is_null() {
        // SAFETY: `c` is a handle from `into_handle`, not yet freed (the contract).
        let _ = catch_unwind(|| drop(unsafe { Box::from_raw(c as *mut Comp) }));
    }
}

/// Maps an instance status.
pub fn status(s: Status) -> FmiStatus {
    match s {
        Status::Ok => OK,
        Status::Warning => WARNING,
        Status::Error => ERROR,
    }
}

/// Runs `f` on the instance behind `c`, catching panics (one across the C ABI would kill the importer).
///
/// # Safety
/// The [module's contract](self).
pub unsafe fn with(c: *mut c_void, f: impl FnOnce(&mut Instance) -> FmiStatus) -> FmiStatus {
    if c.is_null() {
        return ERROR;
    }
    // SAFETY: non-NULL, and a live handle from `into_handle` used by one thread (the contract).
    let comp = unsafe { &mut *(c as *mut Comp) };
    match catch_unwind(AssertUnwindSafe(|| f(&mut comp.inst))) {
        Ok(s) => s,
        Err(_) => {
            let _ = catch_unwind(AssertUnwindSafe(|| comp.inst.error("internal error (panic caught)")));
            comp.inst.phase = Phase::Error;
            FATAL
        }
    }
}

/// A C string, or `None` for NULL.
///
/// # Safety
/// The [module's contract](self).
pub unsafe fn cstr(p: *const c_char) -> Option<String> {
    // SAFETY: non-NULL and NUL-terminated (the contract).
    (!p.is_null()).then(|| unsafe { CStr::from_ptr(p) }.to_string_lossy().into_owned())
}

/// `n` elements at `p`; `None` if `p` is NULL and `n > 0`.
///
/// # Safety
/// `p` is NULL or points to `n` initialised elements that outlive `'a`.
pub unsafe fn slice<'a, T>(p: *const T, n: usize) -> Option<&'a [T]> {
    if n == 0 {
        Some(&[])
    } else if p.is_null() {
        None
    } else {
        Some(std::slice::from_raw_parts(p, n))
    }
}

/// Mutable [`slice()`].
///
/// # Safety
/// As [`slice()`], and nothing else refers to those elements while the slice lives.
pub unsafe fn slice_mut<'a, T>(p: *mut T, n: usize) -> Option<&'a mut [T]> {
    if n == 0 {
        Some(&mut [])
    } else if p.is_null() {
        None
    } else {
        Some(std::slice::from_raw_parts_mut(p, n))
    }
}

/// Reads `n` values of type `ty`; value reference 0 is `time` where `time_vr0` (FMI 3.0).
#[allow(clippy::too_many_arguments)] // the C signature, plus the type and the conversion
///
/// # Safety
/// The [module's contract](self).
pub unsafe fn get_values<T>(
    c: *mut c_void,
    vr: *const u32,
    n: usize,
    out: *mut T,
    n_out: usize,
    ty: Type,
    time_vr0: bool,
    conv: fn(f64) -> T,
) -> FmiStatus {
    with(c, |i| {
        // SAFETY: the arrays hold `n` and `n_out` elements or are NULL, which `slice` refuses.
        let (Some(vr), Some(out)) = (unsafe { slice(vr, n) }, unsafe { slice_mut(out, n_out) }) else {
            return status(i.error("NULL value reference or value array"));
        };
        if n_out < n {
            return status(i.error("fewer values than value references"));
        }
        for (k, &r) in vr.iter().enumerate() {
            if time_vr0 && r == 0 {
                out[k] = conv(i.time());
                continue;
            }
            match i.get(Vr(r), ty) {
                Ok(v) => out[k] = conv(v),
                Err(s) => return status(s),
            }
        }
        OK
    })
}

/// Writes `n` values of type `ty`.
///
/// # Safety
/// The [module's contract](self).
pub unsafe fn set_values<T: Copy>(
    c: *mut c_void,
    vr: *const u32,
    n: usize,
    vals: *const T,
    n_vals: usize,
    ty: Type,
    conv: fn(T) -> f64,
) -> FmiStatus {
    with(c, |i| {
        // SAFETY: the arrays hold `n` and `n_vals` elements or are NULL, which `slice` refuses.
        let (Some(vr), Some(vals)) = (unsafe { slice(vr, n) }, unsafe { slice(vals, n_vals) }) else {
            return status(i.error("NULL value reference or value array"));
        };
        if n_vals < n {
            return status(i.error("fewer values than value references"));
        }
        for (k, &r) in vr.iter().enumerate() {
            let s = i.set(Vr(r), conv(vals[k]), ty);
            if s != Status::Ok {
                return status(s);
            }
        }
        OK
    })
}

/// A type with no variables in these models: fine for zero references.
///
/// # Safety
/// The [module's contract](self).
pub unsafe fn no_such_type(c: *mut c_void, n: usize, what: &str) -> FmiStatus {
    with(c, |i| if n == 0 { OK } else { status(i.error(&format!("this model has no {what} variables"))) })
}

/// GetDirectionalDerivative (FMI 2.0 and 3.0): `nu` unknowns, `nk` knowns with `ns` seed values, `nsens`
/// sensitivities out.
///
/// # Safety
/// The [module's contract](self).
#[allow(clippy::too_many_arguments)] // the C signature
pub unsafe fn directional(
    c: *mut c_void,
    unknowns: *const u32,
    nu: usize,
    knowns: *const u32,
    nk: usize,
    seed: *const f64,
    ns: usize,
    sens: *mut f64,
    nsens: usize,
) -> FmiStatus {
    with(c, |i| {
        // SAFETY: each array holds its count of elements or is NULL, which `slice` refuses.
        let arrays = unsafe { (slice(unknowns, nu), slice(knowns, nk), slice(seed, ns), slice_mut(sens, nsens)) };
        let (Some(u), Some(k), Some(s), Some(out)) = arrays else {
            return status(i.error("GetDirectionalDerivative: a NULL array"));
        };
        let (u, k): (Vec<Vr>, Vec<Vr>) = (u.iter().map(|&r| Vr(r)).collect(), k.iter().map(|&r| Vr(r)).collect());
        status(i.directional_derivative(&u, &k, s, out))
    })
}

/// A model-exchange call on an array of `n` states: `f` with the array, or an error naming `call` and
/// `what` when it is NULL. Shared by the FMI 2.0 and 3.0 state and derivative calls.
///
/// # Safety
/// The [module's contract](self).
pub unsafe fn with_states(
    c: *mut c_void,
    x: *const f64,
    n: usize,
    call: &str,
    what: &str,
    f: impl FnOnce(&mut Instance, &[f64]) -> Status,
) -> FmiStatus {
    // SAFETY: NULL or `n` elements (the contract).
    with(c, |i| match unsafe { slice(x, n) } {
        Some(x) => status(f(i, x)),
        None => status(i.error(&format!("{call}: {what} is NULL"))),
    })
}

/// [`with_states`] for an array the call writes.
///
/// # Safety
/// The [module's contract](self).
pub unsafe fn with_states_mut(
    c: *mut c_void,
    x: *mut f64,
    n: usize,
    call: &str,
    what: &str,
    f: impl FnOnce(&mut Instance, &mut [f64]) -> Status,
) -> FmiStatus {
    // SAFETY: NULL or `n` elements, not aliased during the call (the contract).
    with(c, |i| match unsafe { slice_mut(x, n) } {
        Some(x) => status(f(i, x)),
        None => status(i.error(&format!("{call}: {what} is NULL"))),
    })
}

/// Logs that `name` is not supported and returns an error.
///
/// # Safety
/// The [module's contract](self).
pub unsafe fn unsupported(c: *mut c_void, name: &str) -> FmiStatus {
    with(c, |i| status(i.error(&format!("{name} is not supported by this FMU"))))
}

/// GetFMUstate: a new snapshot, or an overwrite of the one `*state` points to.
///
/// # Safety
/// The [module's contract](self).
pub unsafe fn get_state(c: *mut c_void, state: *mut *mut c_void) -> FmiStatus {
    with(c, |i| {
        if state.is_null() {
            return status(i.error("GetFMUstate: NULL FMUstate pointer"));
        }
        let snap = i.snapshot();
        // SAFETY: `state` is non-NULL (checked above) and points to an FMU state slot; `*state` is NULL
        // or a snapshot this library allocated for this instance (the contract).
        unsafe {
            if (*state).is_null() {
                *state = Box::into_raw(Box::new(snap)) as *mut c_void;
            } else {
                *(*state as *mut Snapshot) = snap;
            }
        }
        OK
    })
}

/// SetFMUstate.
///
/// # Safety
/// The [module's contract](self).
pub unsafe fn set_state(c: *mut c_void, state: *mut c_void) -> FmiStatus {
    with(c, |i| {
        if state.is_null() {
            return status(i.error("SetFMUstate: NULL FMUstate"));
        }
        // SAFETY: non-NULL (checked above) and a state this library returned (the contract).
        status(i.restore(unsafe { &*(state as *const Snapshot) }))
    })
}

/// FreeFMUstate (NULL is fine).
///
/// # Safety
/// The [module's contract](self).
pub unsafe fn free_state(c: *mut c_void, state: *mut *mut c_void) -> FmiStatus {
    with(c, |_| {
        // SAFETY: `state` is non-NULL before it is read; `*state` is NULL or a snapshot this library
        // allocated with `Box` and has not freed (the contract), so it is freed once and the slot cleared.
        if !state.is_null() && unsafe { !(*state).is_null() } {
            unsafe {
                drop(Box::from_raw(*state as *mut Snapshot));
                *state = std::ptr::null_mut();
            }
        }
        OK
    })
}

/// SerializedFMUstateSize.
///
/// # Safety
/// The [module's contract](self).
pub unsafe fn serialized_size(c: *mut c_void, state: *mut c_void, size: *mut usize) -> FmiStatus {
    with(c, |i| {
        if state.is_null() || size.is_null() {
            return status(i.error("SerializedFMUstateSize: NULL argument"));
        }
        // SAFETY: `size` and `state` checked non-NULL above; `state` is one of ours (the contract).
        unsafe { *size = i.serialize(&*(state as *const Snapshot)).len() };
        OK
    })
}

/// SerializeFMUstate.
///
/// # Safety
/// The [module's contract](self).
pub unsafe fn serialize(c: *mut c_void, state: *mut c_void, buf: *mut u8, size: usize) -> FmiStatus {
    with(c, |i| {
        if state.is_null() || buf.is_null() {
            return status(i.error("SerializeFMUstate: NULL argument"));
        }
        // SAFETY: `state` checked non-NULL above and one of ours (the contract).
        let bytes = i.serialize(unsafe { &*(state as *const Snapshot) });
        if bytes.len() > size {
            return status(i.error(&format!("SerializeFMUstate: buffer of {size} bytes, need {}", bytes.len())));
        }
        // SAFETY: `buf` is non-NULL and holds `size >= bytes.len()` bytes (checked above).
        unsafe { std::ptr::copy_nonoverlapping(bytes.as_ptr(), buf, bytes.len()) };
        OK
    })
}

/// DeSerializeFMUstate: a new snapshot from bytes.
///
/// # Safety
/// The [module's contract](self).
pub unsafe fn deserialize(c: *mut c_void, buf: *const u8, size: usize, state: *mut *mut c_void) -> FmiStatus {
    with(c, |i| {
        // SAFETY: `buf` holds `size` bytes or is NULL, which `slice` refuses.
        let Some(bytes) = (unsafe { slice(buf, size) }) else {
            return status(i.error("DeSerializeFMUstate: NULL buffer"));
        };
        if state.is_null() {
            return status(i.error("DeSerializeFMUstate: NULL FMUstate pointer"));
        }
        match i.deserialize(bytes) {
            Ok(snap) => {
                // SAFETY: `state` checked non-NULL above.
                unsafe { *state = Box::into_raw(Box::new(snap)) as *mut c_void };
                OK
            }
            Err(e) => status(i.error(&format!("DeSerializeFMUstate: {e}"))),
        }
    })
}
