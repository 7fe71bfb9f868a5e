//! Size limits answered as the README promises: `RESOURCE_EXHAUSTED`.
//!
//! tonic refuses a request message over the decoding limit with `OUT_OF_RANGE`, and HTTP/2 refuses a header
//! block over its list size with HTTP 431, which gRPC clients report as `UNKNOWN`. [`SizeLayer`] refuses
//! metadata over [`MAX_METADATA`] itself, before the handler runs (the HTTP/2 list size is set far above it,
//! [`HTTP2_HEADER_LIST`], so ours answers first), and rewrites tonic's message-size refusal.

use std::future::Future;
use std::pin::Pin;
use std::task::{Context, Poll};

/// Most request metadata (bytes, counted as HTTP/2 does: each entry's name and value plus 32).
pub const MAX_METADATA: usize = 16 * 1024;
/// The HTTP/2 header list size the server advertises; only a header block over it gets HTTP 431.
pub const HTTP2_HEADER_LIST: u32 = 1024 * 1024;

/// The size of a request's metadata as HTTP/2 counts it (RFC 9113 §6.5.2).
fn metadata_size(h: &http::HeaderMap) -> usize {
    h.iter().map(|(k, v)| k.as_str().len() + v.len() + 32).sum()
}

/// Whether a response is tonic's refusal of a request message over the decoding limit.
fn message_too_large(h: &http::HeaderMap) -> bool {
    h.get("grpc-status").is_some_and(|s| s == "11")
        && tonic::Status::from_header_map(h).is_some_and(|s| s.message().contains("message length too large"))
}

/// Applies the size limits to every call.
#[derive(Debug, Clone, Copy, Default)]
pub struct SizeLayer;

impl<S> tower::Layer<S> for SizeLayer {
    type Service = Sizes<S>;
    fn layer(&self, inner: S) -> Sizes<S> {
        Sizes { inner }
    }
}

/// The service [`SizeLayer`] makes.
#[derive(Debug, Clone)]
pub struct Sizes<S> {
    inner: S,
}

impl<S, B, R> tower::Service<http::Request<B>> for Sizes<S>
where
    S: tower::Service<http::Request<B>, Response = http::Response<R>>,
    S::Future: Send + 'static,
    S::Error: Send + 'static,
    R: Default + Send + 'static,
{
    type Response = http::Response<R>;
    type Error = S::Error;
    type Future = Pin<Box<dyn Future<Output = Result<Self::Response, S::Error>> + Send>>;

    fn poll_ready(&mut self, cx: &mut Context<'_>) -> Poll<Result<(), S::Error>> {
        self.inner.poll_ready(cx)
    }

    fn call(&mut self, req: http::Request<B>) -> Self::Future {
        let size = metadata_size(req.headers());
        if size > MAX_METADATA {
            let s = tonic::Status::resource_exhausted(format!(
                "request metadata is {size} bytes, more than the {MAX_METADATA} a call may send"
            ));
            return Box::pin(std::future::ready(Ok(s.into_http())));
        }
        let call = self.inner.call(req);
        Box::pin(async move {
            let mut resp = call.await?;
            if message_too_large(resp.headers()) {
                let msg = tonic::Status::from_header_map(resp.headers()).map(|s| s.message().to_string());
                let s = tonic::Status::resource_exhausted(msg.unwrap_or_default());
                let _ = s.add_header(resp.headers_mut());
            }
            Ok(resp)
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use tower::{Layer, Service};

    #[tokio::test]
    async fn oversized_metadata_and_messages_are_resource_exhausted() {
        let ok = tower::service_fn(|_: http::Request<()>| async {
            Ok::<_, std::convert::Infallible>(http::Response::new(String::from("done")))
        });
        let big = http::Request::builder().header("x-pad", "p".repeat(MAX_METADATA)).body(()).unwrap();
        let resp = SizeLayer.layer(ok).call(big).await.unwrap();
        assert_eq!(tonic::Status::from_header_map(resp.headers()).unwrap().code(), tonic::Code::ResourceExhausted);
        let small = http::Request::builder().header("x-pad", "p".repeat(100)).body(()).unwrap();
        assert_eq!(SizeLayer.layer(ok).call(small).await.unwrap().into_body(), "done");
        let too_large = tower::service_fn(|_: http::Request<()>| async {
            let s = tonic::Status::out_of_range(
                "Error, decoded message length too large: found 5 bytes, the limit is: 4 bytes",
            );
            Ok::<_, std::convert::Infallible>(s.into_http::<String>())
        });
        let resp = SizeLayer.layer(too_large).call(http::Request::new(())).await.unwrap();
        let s = tonic::Status::from_header_map(resp.headers()).unwrap();
        assert_eq!(s.code(), tonic::Code::ResourceExhausted);
        assert!(s.message().contains("found 5 bytes"), "{s:?}");
    }
}
