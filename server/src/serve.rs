//! Starting the mission server: the runtime in its task, the API on a socket.

use std::net::SocketAddr;

use tokio::net::TcpListener;
use tokio::task::JoinHandle;

use crate::api::{self, ApiConfig};
use crate::runtime::{Hub, Observer, Runtime, RuntimeConfig, RuntimeError};

/// A running server.
#[derive(Debug)]
pub struct Server {
    /// Where it listens.
    pub addr: SocketAddr,
    /// The runtime's handle (tests can use it directly).
    pub hub: Hub,
    runtime: JoinHandle<()>,
    http: JoinHandle<()>,
    stop: Option<tokio::sync::oneshot::Sender<()>>,
}

/// Why the server did not start.
#[derive(Debug, thiserror::Error)]
pub enum ServeError {
    /// The runtime refused its configuration.
    #[error(transparent)]
    Runtime(#[from] RuntimeError),
    /// The address could not be bound.
    #[error("cannot listen on {addr}: {source}")]
    Bind {
        /// The address.
        addr: SocketAddr,
        /// What the OS said.
        source: std::io::Error,
    },
    /// Listening beyond loopback without a token.
    #[error("listening on {0} (not loopback) needs an access token")]
    NeedsToken(SocketAddr),
}

impl Server {
    /// Builds the runtime, binds `listen` (port 0: a free port) and starts serving.
    /// `observers` get every frame, command and event (the recorder).
    pub async fn start(
        runtime: RuntimeConfig,
        api: ApiConfig,
        listen: SocketAddr,
        observers: Vec<Box<dyn Observer>>,
    ) -> Result<Self, ServeError> {
        let mut rt = Runtime::new(runtime)?;
        for o in observers {
            rt.add_observer(o);
        }
        Self::start_runtime(rt, api, listen).await
    }

    /// Serves a runtime built by the caller (e.g. one replaying a recording).
    pub async fn start_runtime(
        rt: Runtime,
        api: ApiConfig,
        listen: SocketAddr,
    ) -> Result<Self, ServeError> {
        if !listen.ip().is_loopback() && api.token.is_none() {
            return Err(ServeError::NeedsToken(listen));
        }
        let hub = rt.hub();
        let listener = TcpListener::bind(listen)
            .await
            .map_err(|source| ServeError::Bind {
                addr: listen,
                source,
            })?;
        let addr = listener.local_addr().map_err(|source| ServeError::Bind {
            addr: listen,
            source,
        })?;
        let (stop_tx, stop_rx) = tokio::sync::oneshot::channel::<()>();
        let (rt_stop_tx, mut rt_stop_rx) = tokio::sync::watch::channel(false);
        let runtime = tokio::spawn(async move {
            rt.run(async move {
                let _ = rt_stop_rx.wait_for(|&s| s).await;
            })
            .await;
        });
        let app = api::router(hub.clone(), api, addr);
        let http = tokio::spawn(async move {
            let _ = axum::serve(listener, app)
                .with_graceful_shutdown(async move {
                    let _ = stop_rx.await;
                })
                .await;
            let _ = rt_stop_tx.send(true);
        });
        Ok(Self {
            addr,
            hub,
            runtime,
            http,
            stop: Some(stop_tx),
        })
    }

    /// `http://ADDR`.
    pub fn url(&self) -> String {
        format!("http://{}", self.addr)
    }

    /// Stops serving and the runtime, and waits for both (open WebSockets are given 2 s).
    pub async fn shutdown(mut self) {
        if let Some(s) = self.stop.take() {
            let _ = s.send(());
        }
        let wait = std::time::Duration::from_secs(2);
        if tokio::time::timeout(wait, &mut self.http).await.is_err() {
            self.http.abort();
        }
        if tokio::time::timeout(wait, &mut self.runtime).await.is_err() {
            self.runtime.abort();
        }
    }
}
