//! FMI 3.0 (next).
