//! `[view]`: the live Foxglove view (`claploc view`, `run --view`, `demo
//! --view`): where it listens and how much it queues per client.

use crate::error::Validator;
use serde::{Deserialize, Serialize};
use std::net::SocketAddr;

/// `[view]`: the live Foxglove view.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ViewConfig {
    /// Local address (`IP:PORT`) the Foxglove SDK's WebSocket server listens on.
    /// Default `"127.0.0.1:8765"` (this machine only; Foxglove's default
    /// port). `0.0.0.0:8765` serves other machines too: the view has no
    /// authentication, so only on a trusted network.
    pub address: String,
    /// Messages queued per client (the SDK's message backlog); a client
    /// that does not keep up loses its oldest. Default 256.
    pub client_backlog: usize,
}

impl Default for ViewConfig {
    fn default() -> Self {
        Self {
            address: "127.0.0.1:8765".into(),
            client_backlog: 256,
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
        v.count_in_range("view.client_backlog", self.client_backlog, 1, 1 << 20);
    }
}
