//! The gRPC server in-process on a free loopback port, for the integration tests: started by [`start`],
//! stopped (and awaited) by [`Running::stop`].

use hawkmoth_grpc::server;
use std::time::Duration;

/// A server running in this process.
pub struct Running {
    /// A connected channel.
    pub channel: tonic::transport::Channel,
    stop: tokio::sync::oneshot::Sender<()>,
    handle: tokio::task::JoinHandle<Result<(), Box<dyn std::error::Error + Send + Sync>>>,
}

/// Starts the server with default options on 127.0.0.1, port chosen by the kernel.
pub async fn start() -> Running {
    let listener = tokio::net::TcpListener::bind("127.0.0.1:0").await.unwrap();
    let addr = listener.local_addr().unwrap();
    let (stop, stopped) = tokio::sync::oneshot::channel::<()>();
    let opts = server::Options { addr, tokens: Vec::new(), limits: Default::default(), drain: Duration::from_secs(2) };
    let handle = tokio::spawn(server::serve_with(listener, opts, async {
        let _ = stopped.await;
    }));
    let channel = tonic::transport::Endpoint::from_shared(format!("http://{addr}")).unwrap().connect().await.unwrap();
    Running { channel, stop, handle }
}

impl Running {
    /// Shuts the server down and waits for it to finish cleanly.
    pub async fn stop(self) {
        self.stop.send(()).unwrap();
        self.handle.await.unwrap().unwrap();
    }
}
