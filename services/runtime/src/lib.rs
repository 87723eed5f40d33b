//! The shared real-time runtime of every claploc process.
//!
//! A service binary is a thin main over its algorithm's step; this crate is
//! everything else:
//!
//! * [`Runtime`]: the process's iceoryx2 node, named after the process, under
//!   the stack's prefix (`[runtime] prefix`, so tests and several robots'
//!   stacks are isolated), with iceoryx2's signal handling disabled in
//!   favour of [`shutdown`]; the process settings of `[runtime.<name>]`
//!   (core pinning, `SCHED_FIFO`, `mlockall`: used where permitted, a warning
//!   where not); health accounting published as `Health` on
//!   [`topics::HEALTH`] every health period.
//! * [`topics`]: the one table of services (name, message type, QoS). Every
//!   process opens services only through it, so they all ask for the same QoS.
//! * [`Publisher`] / [`Subscriber`]: typed ports. `publish` stamps `seq` and
//!   `publish_ns`, sends and notifies the paired `<name>/notify` event;
//!   `drain` reads every new sample and counts sequence gaps as drops.
//! * [`Runtime::run`]: the event loop, an iceoryx2 WaitSet with the inputs'
//!   listeners, an absolute-grid `timerfd` for periodic work, the health
//!   timer and the shutdown event. It sleeps when idle and returns on
//!   SIGINT/SIGTERM.
//! * [`admin`]: dead-node cleanup for the supervisor and prefix teardown for
//!   tests; [`Backoff`]: the supervisor's restart delays; [`probe`]: the raw transport latency probe.
//! * [`StampGate`]: an input's guard against stamps going backwards, with
//!   a resync for a source that restarted its clock.
//! * [`service`]: what every service `main` shares: `--config`/`--prefix`
//!   ([`service::ServiceArgs`]), logging through `tracing` filtered by
//!   `CLAPLOC_LOG`, thinned error logs for loops, the exit status.
//!
//! # A complete service
//!
//! An InEKF-like service: waits for IMU samples, steps its filter on each,
//! publishes odometry; rejects bad samples with a reason code it documents.
//!
//! ```no_run
//! use claploc_runtime::{Runtime, Wake, topics};
//! use shared_types::Odometry;
//! use std::ops::ControlFlow;
//! use std::time::Duration;
//!
//! shared_types::reject_reasons! {
//!     /// This service's `Health::rejected` reasons (codes and names derived).
//!     enum Reject {
//!         /// A sample with a non-finite rate.
//!         NonFinite,
//!     }
//! }
//!
//! fn main() -> Result<(), Box<dyn std::error::Error>> {
//!     let config = rt_config::Config::load_or_default(None)?;
//!     // Node "inekf" under config.runtime.prefix, pinned as configured;
//!     // a cycle over 2 ms (the 500 Hz period) is a deadline miss.
//!     let rt = Runtime::new("inekf", &config.runtime)?.with_period(Duration::from_millis(2));
//!     let imu = rt.subscriber(&topics::IMU)?;
//!     let odometry = rt.publisher(&topics::ODOMETRY)?;
//!     let mut out = Odometry::default(); // preallocated, reused every step
//!
//!     let exit = rt.run(&[&imu], None, |wake| {
//!         if let Wake::Input(0) = wake {
//!             let drained = imu.drain(|sample| {
//!                 if !sample.gyro.iter().all(|g| g.is_finite()) {
//!                     rt.reject(Reject::NonFinite);
//!                     return;
//!                 }
//!                 // out = filter.step(sample) ... (the algorithm crate)
//!                 out.header.stamp_ns = sample.header.stamp_ns;
//!                 out.header.origin_ns = sample.header.origin_ns;
//!                 if let Err(e) = odometry.publish(&out) {
//!                     tracing::warn!("inekf: {e}");
//!                 }
//!             });
//!             if let Err(e) = drained {
//!                 tracing::warn!("inekf: {e}");
//!             }
//!         }
//!         ControlFlow::Continue(())
//!     })?;
//!     tracing::info!("inekf: leaving ({exit:?})");
//!     Ok(()) // ports, then the runtime and its node, drop here: nothing stale
//! }
//! ```
//!
//! A periodic service passes `Some(period)` as `tick` and gets
//! [`Wake::Tick`] on an absolute grid; ticks it was too late for are counted
//! as deadline misses. A service that also reads a socket passes it to
//! [`Runtime::run_with`] as a [`Readable`] and gets [`Wake::Readable`] as
//! soon as a datagram arrives (the WaitSet waits on the descriptor; no
//! polling).
#![warn(missing_docs)]

pub mod admin;
mod backoff;
mod clock;
mod error;
pub mod health;
mod port;
pub mod probe;
pub mod process;
mod runtime;
pub mod service;
pub mod shutdown;
mod timer;
pub mod topics;

pub use backoff::Backoff;
pub use clock::{monotonic_ns, realtime_and_monotonic_ns};
pub use error::RuntimeError;
pub use port::{Input, Publisher, Subscriber, open_event, open_service};
pub use runtime::{Exit, Readable, Runtime, Wake};
pub use shared_types::stamp::{StampGate, StampVerdict};
pub use timer::Timer;
pub use topics::{Message, Qos, Topic};
