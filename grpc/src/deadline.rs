//! The client's deadline, answered as gRPC specifies: `DEADLINE_EXCEEDED` (the same layer applies the
//! size limits of [`super::sizes`]).
//!
//! tonic enforces `grpc-timeout` itself, around every handler, and ends a call whose handler is still
//! running at the deadline with `CANCELLED` ("Timeout expired"). [`DeadlineLayer`] sits inside tonic's
//! timer and answers `DEADLINE_EXCEEDED` a little earlier ([`MARGIN`]); dropping the handler's future stops
//! its work (the handlers' `CancelOnDrop`). Streaming handlers return their stream at once, so for them
//! this only bounds the start; the streams watch the deadline themselves ([`crate::runtime::until`]).

use std::future::Future;
use std::pin::Pin;
use std::task::{Context, Poll};
use std::time::Duration;

/// How much earlier than the client's deadline this layer answers: enough that its timer fires on an
/// earlier tick of tokio's millisecond timer wheel than tonic's, which started a moment before it.
pub const MARGIN: Duration = Duration::from_millis(2);

/// The duration of a `grpc-timeout` header value (`"250m"`, `"3S"`, ...), `None` if it is malformed.
pub fn parse_timeout(v: &str) -> Option<Duration> {
    let (digits, unit) = v.split_at(v.len().checked_sub(1)?);
    if digits.is_empty() || digits.len() > 8 || !digits.bytes().all(|b| b.is_ascii_digit()) {
        return None;
    }
    let n: u64 = digits.parse().ok()?;
    Some(match unit {
        "H" => Duration::from_secs(n.saturating_mul(3600)),
        "M" => Duration::from_secs(n.saturating_mul(60)),
        "S" => Duration::from_secs(n),
        "m" => Duration::from_millis(n),
        "u" => Duration::from_micros(n),
        "n" => Duration::from_nanos(n),
        _ => return None,
    })
}

/// Wraps every call in the client's deadline, less [`MARGIN`], and in the size limits
/// ([`super::sizes`]): metadata over its bound is refused before the handler runs, and tonic's refusal of
/// an oversized message is answered `RESOURCE_EXHAUSTED`.
#[derive(Debug, Clone, Copy, Default)]
pub struct DeadlineLayer;

impl<S> tower::Layer<S> for DeadlineLayer {
    type Service = Deadline<S>;
    fn layer(&self, inner: S) -> Deadline<S> {
        Deadline { inner }
    }
}

/// The service [`DeadlineLayer`] makes.
#[derive(Debug, Clone)]
pub struct Deadline<S> {
    inner: S,
}

impl<S, B, R> tower::Service<http::Request<B>> for Deadline<S>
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
        if let Err(refused) = super::sizes::check_metadata(req.headers()) {
            return Box::pin(std::future::ready(Ok(refused.into_http())));
        }
        // The deadline is fixed now, when tonic starts its own timer, not when the future is first polled:
        // under load that first poll can come later than the margin.
        let deadline = req
            .headers()
            .get("grpc-timeout")
            .and_then(|v| v.to_str().ok())
            .and_then(parse_timeout)
            .map(|d| tokio::time::Instant::now() + d.saturating_sub(MARGIN));
        let call = self.inner.call(req);
        Box::pin(async move {
            let resp = match deadline {
                None => call.await,
                Some(at) => match tokio::time::timeout_at(at, call).await {
                    Ok(r) => r,
                    Err(_) => Ok(tonic::Status::deadline_exceeded("the call's deadline passed").into_http()),
                },
            };
            resp.map(super::sizes::message_size_status)
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_every_unit_and_refuses_the_rest() {
        assert_eq!(parse_timeout("250m"), Some(Duration::from_millis(250)));
        assert_eq!(parse_timeout("3S"), Some(Duration::from_secs(3)));
        assert_eq!(parse_timeout("2H"), Some(Duration::from_secs(7200)));
        assert_eq!(parse_timeout("7n"), Some(Duration::from_nanos(7)));
        for bad in ["", "m", "12", "1x", "-1m", "123456789S", "1.5S"] {
            assert_eq!(parse_timeout(bad), None, "{bad}");
        }
    }

    /// The layer alone, without a client's timer to race: a handler still running at the deadline is
    /// answered DEADLINE_EXCEEDED, one that finishes in time passes through.
    #[tokio::test]
    async fn answers_deadline_exceeded_before_the_deadline() {
        use tower::{Layer, Service};
        let slow = tower::service_fn(|_: http::Request<()>| async {
            tokio::time::sleep(Duration::from_secs(5)).await;
            Ok::<_, std::convert::Infallible>(http::Response::new(String::from("done")))
        });
        let mut svc = DeadlineLayer.layer(slow);
        let req = || http::Request::builder().header("grpc-timeout", "50m").body(()).unwrap();
        let t0 = tokio::time::Instant::now();
        let resp = svc.call(req()).await.unwrap();
        // Not the handler's 5 s (the exact instant, 2 ms early, is tokio's timer's to keep).
        assert!(t0.elapsed() < Duration::from_secs(1), "{:?}", t0.elapsed());
        assert_eq!(tonic::Status::from_header_map(resp.headers()).unwrap().code(), tonic::Code::DeadlineExceeded);
        let quick = tower::service_fn(|_: http::Request<()>| async {
            Ok::<_, std::convert::Infallible>(http::Response::new(String::from("done")))
        });
        let resp = DeadlineLayer.layer(quick).call(req()).await.unwrap();
        assert_eq!(resp.into_body(), "done");
    }
}
