//! `hawkmoth-grpc`: the gRPC service over the core: generated stubs, the proto↔core conversion, the three
//! services, the runtime their work runs on, and the server (health, reflection, tokens, shutdown). The
//! `hawkmoth-server` binary serves it alone; Rust tests start it in-process with
//! [`server::serve_with`].

#![deny(missing_docs)]

pub mod analysis;
pub mod cli;
pub mod control;
pub mod convert;
pub mod deadline;
pub mod runtime;
pub mod server;
pub mod sessions;
pub mod simulation;
pub mod sizes;

/// Generated protocol types and service stubs (`proto/hawkmoth/v1/hawkmoth.proto`).
#[allow(clippy::all, missing_docs)]
pub mod pb {
    tonic::include_proto!("hawkmoth.v1");
    /// The encoded file descriptor set, for server reflection.
    pub const FILE_DESCRIPTOR_SET: &[u8] = include_bytes!(concat!(env!("OUT_DIR"), "/hawkmoth_descriptor.bin"));
}
