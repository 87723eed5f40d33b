//! `[view]`: the live Foxglove view (`claploc view`, `run --view`, `demo
//! --view`): where it listens and how much it queues.

use crate::error::Validator;
use serde::{Deserialize, Serialize};
use std::net::SocketAddr;

/// `[view]`: the live Foxglove view.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ViewConfig {
    /// Local address (`IP:PORT`) the Foxglove WebSocket server listens on.
    /// Default `"127.0.0.1:8765"` (this machine only; Foxglove's default
    /// port). `0.0.0.0:8765` serves other machines too: the view has no
    /// authentication, so only on a trusted network.
    pub address: String,
    /// Messages queued between the reader of the services and the server
    /// thread; more are dropped and counted. Default 1024.
    pub queue: usize,
    /// Messages queued per client; a client that does not keep up loses
    /// its oldest (counted). Default 256.
    pub client_backlog: usize,
    /// Clients at once; more are refused. Default 8.
    pub max_clients: usize,
}

impl Default for ViewConfig {
    fn default() -> Self {
        Self {
            address: "127.0.0.1:8765".into(),
            queue: 1024,
            client_backlog: 256,
            max_clients: 8,
        }
    }
}

impl ViewConfig {
    pub(crate) fn validate(&self, v: &mut Validator) {
        v.check(
            self.address.parse::<SocketAddr>().is_ok(),
            "view.address",
            &format!("{:?} is not an IP:PORT address", self.address),
        );
        v.count_in_range("view.queue", self.queue, 1, 1 << 20);
        v.count_in_range("view.client_backlog", self.client_backlog, 1, 1 << 20);
        v.count_in_range("view.max_clients", self.max_clients, 1, 64);
    }
}
