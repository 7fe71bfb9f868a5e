//! Size limits answered as the README promises: `RESOURCE_EXHAUSTED`.
//!
//! tonic refuses a request message over the decoding limit with `OUT_OF_RANGE`, and HTTP/2 refuses a header
//! block over its list size with HTTP 431, which gRPC clients report as `UNKNOWN`. The server refuses
//! metadata over [`MAX_METADATA`] itself, before the handler runs (the HTTP/2 list size is set far above it,
//! [`HTTP2_HEADER_LIST`], so ours answers first), and rewrites tonic's message-size refusal. The server's
//! one layer ([`super::deadline::DeadlineLayer`]) applies both.

/// Most request metadata (bytes, counted as HTTP/2 does: each entry's name and value plus 32).
pub const MAX_METADATA: usize = 16 * 1024;
/// The HTTP/2 header list size the server advertises; only a header block over it gets HTTP 431.
pub const HTTP2_HEADER_LIST: u32 = 1024 * 1024;

/// The size of a request's metadata as HTTP/2 counts it (RFC 9113 §6.5.2).
fn metadata_size(h: &http::HeaderMap) -> usize {
    h.iter().map(|(k, v)| k.as_str().len() + v.len() + 32).sum()
}

/// `Err` with the status to answer when a request's metadata is over [`MAX_METADATA`].
pub fn check_metadata(h: &http::HeaderMap) -> Result<(), tonic::Status> {
    let size = metadata_size(h);
    if size > MAX_METADATA {
        return Err(tonic::Status::resource_exhausted(format!(
            "request metadata is {size} bytes, more than the {MAX_METADATA} a call may send"
        )));
    }
    Ok(())
}

/// Whether a response is tonic's refusal of a request message over the decoding limit.
fn message_too_large(h: &http::HeaderMap) -> bool {
    h.get("grpc-status").is_some_and(|s| s == "11")
        && tonic::Status::from_header_map(h).is_some_and(|s| s.message().contains("message length too large"))
}

/// The response, with tonic's `OUT_OF_RANGE` refusal of an oversized request message answered
/// `RESOURCE_EXHAUSTED` (its message kept); any other response unchanged.
pub fn message_size_status<R>(mut resp: http::Response<R>) -> http::Response<R> {
    if message_too_large(resp.headers()) {
        let msg = tonic::Status::from_header_map(resp.headers()).map(|s| s.message().to_string());
        let _ = tonic::Status::resource_exhausted(msg.unwrap_or_default()).add_header(resp.headers_mut());
    }
    resp
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::deadline::DeadlineLayer;
    use tower::{Layer, Service};

    #[tokio::test]
    async fn oversized_metadata_and_messages_are_resource_exhausted() {
        let ok = tower::service_fn(|_: http::Request<()>| async {
            Ok::<_, std::convert::Infallible>(http::Response::new(String::from("done")))
        });
        let big = http::Request::builder().header("x-pad", "p".repeat(MAX_METADATA)).body(()).unwrap();
        let resp = DeadlineLayer.layer(ok).call(big).await.unwrap();
        assert_eq!(tonic::Status::from_header_map(resp.headers()).unwrap().code(), tonic::Code::ResourceExhausted);
        let small = http::Request::builder().header("x-pad", "p".repeat(100)).body(()).unwrap();
        assert_eq!(DeadlineLayer.layer(ok).call(small).await.unwrap().into_body(), "done");
        let too_large = tower::service_fn(|_: http::Request<()>| async {
            let s = tonic::Status::out_of_range(
                "Error, decoded message length too large: found 5 bytes, the limit is: 4 bytes",
            );
            Ok::<_, std::convert::Infallible>(s.into_http::<String>())
        });
        let resp = DeadlineLayer.layer(too_large).call(http::Request::new(())).await.unwrap();
        let s = tonic::Status::from_header_map(resp.headers()).unwrap();
        assert_eq!(s.code(), tonic::Code::ResourceExhausted);
        assert!(s.message().contains("found 5 bytes"), "{s:?}");
    }
}
