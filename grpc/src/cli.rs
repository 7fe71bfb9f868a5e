//! The server's own command line, shared by `hawkmoth serve` / `hawkmoth health` and the lean
//! `hawkmoth-server` binary (the one the container runs): the options, start-up and the health probe.

use std::path::PathBuf;

/// The options of `serve`.
#[derive(Debug, clap::Args)]
pub struct ServeArgs {
    /// Listen address (use 0.0.0.0:50051 inside a container).
    #[arg(long, default_value = "127.0.0.1:50051")]
    pub addr: std::net::SocketAddr,
    /// File of bearer tokens the hawkmoth services then require, one per line, one per tenant: a tenant sees
    /// only its own sessions (health and reflection stay open).
    #[arg(long)]
    pub token_file: Option<PathBuf>,
    /// Most sessions at once.
    #[arg(long, default_value_t = 1024)]
    pub max_sessions: usize,
    /// Seconds after which an untouched session is dropped.
    #[arg(long, default_value_t = 900)]
    pub idle_timeout: u64,
    /// Seconds in-flight calls may run after SIGINT/SIGTERM.
    #[arg(long, default_value_t = 4)]
    pub drain: u64,
}

/// The options of `health`.
#[derive(Debug, clap::Args)]
pub struct HealthArgs {
    /// Server address.
    #[arg(long, default_value = "127.0.0.1:50051")]
    pub addr: std::net::SocketAddr,
}

/// Serves until SIGINT/SIGTERM (see [`crate::server::serve`]); an error is one line for stderr.
pub fn serve(ServeArgs { addr, token_file, max_sessions, idle_timeout, drain }: ServeArgs) -> Result<(), String> {
    let tokens: Vec<String> = match token_file {
        Some(p) => {
            let text = std::fs::read_to_string(&p).map_err(|e| format!("cannot read `{}`: {e}", p.display()))?;
            parse_tokens(&text).map_err(|e| format!("{}: {e}", p.display()))?
        }
        None => Vec::new(),
    };
    if !addr.ip().is_loopback() && tokens.is_empty() {
        eprintln!("hawkmoth: warning: serving on {addr} without --token-file: anyone who can reach it can use it");
    }
    let opts = crate::server::Options {
        addr,
        tokens,
        limits: crate::sessions::Limits {
            max_sessions,
            idle_timeout: std::time::Duration::from_secs(idle_timeout),
            ..Default::default()
        },
        drain: std::time::Duration::from_secs(drain),
    };
    let rt = tokio::runtime::Builder::new_multi_thread().enable_all().build().map_err(|e| e.to_string())?;
    let served = rt.block_on(crate::server::serve(opts)).map_err(|e| format!("server: {e}"));
    // The drain is over: a worker still computing (it stops at its next poll of the shutdown flag) must not
    // hold the exit, as dropping the runtime would, waiting for every blocking task.
    rt.shutdown_timeout(std::time::Duration::from_millis(200));
    served
}

/// The tokens of a token file: one per line, surrounding blanks ignored, blank lines and `#` comment lines
/// skipped. A token must be one that a client can send (RFC 6750's `b64token`: letters, digits and
/// `-._~+/`, then any `=`), and each tenant's must differ: anything else is refused here, naming the line,
/// rather than becoming a token no request can ever match.
pub fn parse_tokens(text: &str) -> Result<Vec<String>, String> {
    let mut tokens: Vec<String> = Vec::new();
    for (n, line) in text.lines().enumerate().map(|(i, l)| (i + 1, l.trim())) {
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let body = line.trim_end_matches('=');
        let ok = !body.is_empty() && body.chars().all(|c| c.is_ascii_alphanumeric() || "-._~+/".contains(c));
        if !ok {
            return Err(format!(
                "line {n}: not a bearer token (RFC 6750: letters, digits and -._~+/ then any =, no spaces): `{}`",
                hawkmoth::echo(line)
            ));
        }
        if let Some(first) = tokens.iter().position(|t| t == line) {
            return Err(format!("line {n}: the same token as line {} (each tenant needs its own)", first + 1));
        }
        tokens.push(line.to_string());
    }
    if tokens.is_empty() {
        return Err("no token in it".into());
    }
    Ok(tokens)
}

/// Asks a running server for its health: `Ok` if it is SERVING (for container HEALTHCHECKs).
pub fn health(HealthArgs { addr }: HealthArgs) -> Result<(), String> {
    let rt = tokio::runtime::Builder::new_current_thread().enable_all().build().map_err(|e| e.to_string())?;
    rt.block_on(async {
        let ch = tonic::transport::Endpoint::from_shared(format!("http://{addr}"))
            .map_err(|e| e.to_string())?
            .connect_timeout(std::time::Duration::from_secs(2))
            .timeout(std::time::Duration::from_secs(2))
            .connect()
            .await
            .map_err(|e| format!("cannot reach {addr}: {e}"))?;
        let mut c = tonic_health::pb::health_client::HealthClient::new(ch);
        let r = c
            .check(tonic_health::pb::HealthCheckRequest { service: String::new() })
            .await
            .map_err(|e| format!("health check failed: {e}"))?;
        if r.into_inner().status == tonic_health::pb::health_check_response::ServingStatus::Serving as i32 {
            Ok(())
        } else {
            Err("not serving".into())
        }
    })
}

#[cfg(test)]
mod tests {
    use super::parse_tokens;

    #[test]
    fn a_token_file_skips_comments_and_refuses_what_no_client_can_send() {
        assert_eq!(parse_tokens("# tenants\n alpha-1 \n\n#beta\nb/c+d==\n").unwrap(), ["alpha-1", "b/c+d=="]);
        for (text, line) in [("ok\ntoken with space\n", "line 2"), ("jäger\n", "line 1"), ("a\n=\n", "line 2")] {
            let e = parse_tokens(text).unwrap_err();
            assert!(e.starts_with(line), "{text:?}: {e}");
        }
        assert!(parse_tokens("x\ny\nx\n").unwrap_err().contains("line 3: the same token as line 1"));
        assert_eq!(parse_tokens("# only a comment\n").unwrap_err(), "no token in it");
    }
}
