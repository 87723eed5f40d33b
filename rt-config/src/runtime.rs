//! `[runtime]`: how the real-time services run as processes.
//!
//! The iceoryx2 prefix that isolates one robot's stack, the health report
//! rate, and per service: whether the launcher starts it, the core it is
//! pinned to, an optional `SCHED_FIFO` priority and `mlockall`. Pinning,
//! priority and locking are used where the OS permits them; where not, the
//! service prints a warning and runs anyway.

use crate::error::Validator;
use serde::{Deserialize, Serialize};

/// Longest accepted iceoryx2 prefix, bytes (iceoryx2 appends its own names
/// to it to form file names, which must stay under the OS limit of 255).
pub const MAX_PREFIX_LEN: usize = 64;

/// Largest accepted `runtime.cpu_dma_latency_us`, us (1 s; a larger request
/// would not restrict any idle state).
pub const MAX_CPU_DMA_LATENCY_US: u32 = 1_000_000;

/// `[runtime]`: process settings of the real-time services.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RuntimeConfig {
    /// iceoryx2 `global.prefix`: every shared-memory resource of this stack is
    /// named with it, so two stacks with different prefixes on one machine do
    /// not see each other. ASCII letters, digits, `_`, `-`, `.`. Default `"claploc_"`.
    pub prefix: String,
    /// Rate at which every service publishes its `Health`, Hz. Default 1.0.
    pub health_hz: f64,
    /// First delay before the launcher restarts a child that died, s; doubled
    /// after every further death up to `restart_backoff_max_s`. Default 0.1.
    pub restart_backoff_initial_s: f64,
    /// Longest delay between restarts, s. Default 5.0.
    pub restart_backoff_max_s: f64,
    /// A child that ran this long since its last start resets the back-off to
    /// `restart_backoff_initial_s`, s. Default 10.0.
    pub restart_backoff_reset_s: f64,
    /// The launcher's watchdog, s: a child that has published `Health` and
    /// then publishes none for this long is taken as hung (its loop blocked,
    /// or nothing wakes it) and is killed, so that it is restarted like a
    /// child that died. A child is watched from its first report on. 0: no
    /// watchdog. At least two health periods (2 / `health_hz`) otherwise.
    /// Default 3.0.
    pub watchdog_s: f64,
    /// Longest CPU wake-up latency the launcher asks the kernel for while the
    /// stack runs (PM QoS, `/dev/cpu_dma_latency`), us: idle cores stay in
    /// idle states that exit within it (0: they poll instead of halting).
    /// Trades idle power for the wake-up time of the next sample. Used where
    /// permitted (the file is root's by default), a warning where not.
    /// Absent (default): no request, the kernel's own idle policy.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub cpu_dma_latency_us: Option<u32>,
    /// Lockstep replay mode: every service wakes on every input it reads
    /// (no periodic timers), takes the newest stamp it read as the time
    /// (not the host clock), and publishes a `Progress` report on
    /// `claploc/progress` after every step, so `claploc trace replay
    /// --lockstep` can send each input only when the previous one has gone
    /// through the whole pipeline. For testing and reproducing runs, never
    /// on a robot. Default false.
    pub lockstep: bool,
    /// `[runtime.intake]`: the vision-landmark intake.
    pub intake: ServiceSettings,
    /// `[runtime.inekf]`: the 500 Hz invariant EKF.
    pub inekf: ServiceSettings,
    /// `[runtime.clap-local]`: the CLAP local path.
    #[serde(rename = "clap-local")]
    pub clap_local: ServiceSettings,
    /// `[runtime.global-verifier]`: the global K-means verifier.
    #[serde(rename = "global-verifier")]
    pub global_verifier: ServiceSettings,
    /// `[runtime.fusion]`: the particle filter and merge stage.
    pub fusion: ServiceSettings,
}

impl Default for RuntimeConfig {
    fn default() -> Self {
        Self {
            prefix: "claploc_".to_string(),
            health_hz: 1.0,
            restart_backoff_initial_s: 0.1,
            restart_backoff_max_s: 5.0,
            restart_backoff_reset_s: 10.0,
            watchdog_s: 3.0,
            cpu_dma_latency_us: None,
            lockstep: false,
            intake: ServiceSettings::default(),
            inekf: ServiceSettings::default(),
            clap_local: ServiceSettings::default(),
            global_verifier: ServiceSettings::default(),
            fusion: ServiceSettings::default(),
        }
    }
}

/// Process settings of one service.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ServiceSettings {
    /// The launcher starts this service. Default true.
    pub enabled: bool,
    /// CPU core (0-based) the process is pinned to; absent: not pinned.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub core: Option<usize>,
    /// `SCHED_FIFO` priority (1..=99); absent: the normal scheduler.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub priority: Option<u8>,
    /// Lock all current and future pages in RAM (`mlockall`). Default false.
    pub mlockall: bool,
}

impl Default for ServiceSettings {
    fn default() -> Self {
        Self {
            enabled: true,
            core: None,
            priority: None,
            mlockall: false,
        }
    }
}

impl RuntimeConfig {
    /// The names of the services, as their `[runtime.<name>]` tables and
    /// process (node) names spell them, in launch order.
    pub const SERVICE_NAMES: [&'static str; 5] =
        ["intake", "inekf", "clap-local", "global-verifier", "fusion"];

    /// The settings of a service by its name (one of [`Self::SERVICE_NAMES`]).
    pub fn service(&self, name: &str) -> Option<&ServiceSettings> {
        match name {
            "intake" => Some(&self.intake),
            "inekf" => Some(&self.inekf),
            "clap-local" => Some(&self.clap_local),
            "global-verifier" => Some(&self.global_verifier),
            "fusion" => Some(&self.fusion),
            _ => None,
        }
    }

    pub(crate) fn validate(&self, v: &mut Validator) {
        v.check(
            !self.prefix.is_empty(),
            "runtime.prefix",
            "must not be empty",
        );
        v.check(
            self.prefix.len() <= MAX_PREFIX_LEN,
            "runtime.prefix",
            &format!(
                "must be at most {MAX_PREFIX_LEN} bytes (got {})",
                self.prefix.len()
            ),
        );
        v.check(
            self.prefix
                .bytes()
                .all(|b| b.is_ascii_alphanumeric() || b == b'_' || b == b'-' || b == b'.'),
            "runtime.prefix",
            &format!(
                "may contain only ASCII letters, digits, '_', '-' and '.' (got {:?})",
                self.prefix
            ),
        );
        v.in_range("runtime.health_hz", self.health_hz, 0.01, 100.0);
        v.check(
            self.watchdog_s == 0.0
                || (self.watchdog_s.is_finite()
                    && self.health_hz > 0.0
                    && self.watchdog_s >= 2.0 / self.health_hz),
            "runtime.watchdog_s",
            "must be 0 (no watchdog) or at least two health periods (2 / runtime.health_hz s)",
        );
        v.positive(
            "runtime.restart_backoff_initial_s",
            self.restart_backoff_initial_s,
        );
        v.positive("runtime.restart_backoff_max_s", self.restart_backoff_max_s);
        v.check(
            self.restart_backoff_max_s >= self.restart_backoff_initial_s,
            "runtime.restart_backoff_max_s",
            "must not be less than runtime.restart_backoff_initial_s",
        );
        v.positive(
            "runtime.restart_backoff_reset_s",
            self.restart_backoff_reset_s,
        );
        if let Some(us) = self.cpu_dma_latency_us {
            v.count_in_range(
                "runtime.cpu_dma_latency_us",
                us as usize,
                0,
                MAX_CPU_DMA_LATENCY_US as usize,
            );
        }
        for name in Self::SERVICE_NAMES {
            if let Some(s) = self.service(name) {
                s.validate(&format!("runtime.{name}"), v);
            }
        }
    }
}

impl ServiceSettings {
    fn validate(&self, key: &str, v: &mut Validator) {
        if let Some(core) = self.core {
            v.count_in_range(&format!("{key}.core"), core, 0, 1023);
        }
        if let Some(p) = self.priority {
            v.count_in_range(&format!("{key}.priority"), p as usize, 1, 99);
        }
    }
}

#[cfg(test)]
mod tests {
    use crate::Config;

    fn err(text: &str) -> String {
        Config::from_toml_str(text, None).unwrap_err().to_string()
    }

    #[test]
    fn per_service_tables_parse() {
        let c = Config::from_toml_str(
            "[runtime]\nprefix = \"robot3_\"\n[runtime.inekf]\ncore = 1\npriority = 80\nmlockall = true\n[runtime.clap-local]\nenabled = false\n",
            None,
        )
        .unwrap();
        assert_eq!(c.runtime.prefix, "robot3_");
        assert_eq!(c.runtime.inekf.core, Some(1));
        assert_eq!(c.runtime.inekf.priority, Some(80));
        assert!(c.runtime.inekf.mlockall);
        assert!(!c.runtime.clap_local.enabled);
        assert!(c.runtime.fusion.enabled);
        assert_eq!(c.runtime.service("clap-local"), Some(&c.runtime.clap_local));
        assert_eq!(c.runtime.service("nonsense"), None);
    }

    #[test]
    fn bad_values_name_their_key() {
        let cases: &[(&str, &str)] = &[
            ("[runtime]\nprefix = \"\"\n", "runtime.prefix"),
            ("[runtime]\nprefix = \"a/b\"\n", "runtime.prefix"),
            ("[runtime]\nhealth_hz = 0.0\n", "runtime.health_hz"),
            ("[runtime]\nwatchdog_s = 1.0\n", "runtime.watchdog_s"),
            ("[runtime]\nwatchdog_s = -3.0\n", "runtime.watchdog_s"),
            (
                "[runtime]\ncpu_dma_latency_us = 2000000\n",
                "runtime.cpu_dma_latency_us",
            ),
            ("[runtime]\ncpu_dma_latency_us = -1\n", "cpu_dma_latency_us"),
            (
                "[runtime]\nrestart_backoff_initial_s = 2.0\nrestart_backoff_max_s = 1.0\n",
                "runtime.restart_backoff_max_s",
            ),
            (
                "[runtime.fusion]\npriority = 0\n",
                "runtime.fusion.priority",
            ),
            (
                "[runtime.fusion]\npriority = 100\n",
                "runtime.fusion.priority",
            ),
            ("[runtime.inekf]\ncore = 5000\n", "runtime.inekf.core"),
            ("[runtime.inekf]\ncpu = 1\n", "unknown field"),
            ("[runtime.planner]\nenabled = true\n", "unknown field"),
        ];
        for (text, needle) in cases {
            let e = err(text);
            assert!(e.contains(needle), "{text:?}: {e:?} lacks {needle:?}");
        }
    }
}
