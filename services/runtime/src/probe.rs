//! The raw transport probe: one-hop latency and round trip of a stream
//! between two processes over plain iceoryx2, through exactly the mechanism
//! the services use (publish + notify -> WaitSet wake-up -> drain).
//!
//! The probe process publishes pings on an absolute-grid timer; the echo
//! process (`run_echo`, a second OS process) wakes on each, stamps its
//! receive time and answers with a pong. One hop = echo receive time minus
//! ping publish time; round trip = pong arrival minus ping publish time. Both
//! processes read the same `CLOCK_MONOTONIC`, so the one-hop figure needs no
//! clock alignment.

use crate::clock::monotonic_ns;
use crate::error::RuntimeError;
use crate::port::{Publisher, Subscriber};
use crate::runtime::{Exit, Runtime, Wake};
use crate::topics::{Qos, Topic};
use core::ops::ControlFlow;
use hdrhistogram::Histogram;
use iceoryx2_bb_derive_macros::ZeroCopySend;
use iceoryx2_bb_elementary_traits::zero_copy_send::ZeroCopySend;
use shared_types::Header;
use std::time::Duration;

/// A probe message, the size of an `ImuSample` (80 bytes).
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, ZeroCopySend)]
#[type_name("claploc::ProbeSampleV1")]
pub struct ProbeSample {
    /// Header (stamped by the publisher).
    pub header: Header,
    /// In a pong: `seq` of the ping it answers.
    pub ping_seq: u64,
    /// In a pong: `publish_ns` of the ping.
    pub ping_publish_ns: u64,
    /// In a pong: `CLOCK_MONOTONIC` ns at which the echo had the ping in hand.
    pub echo_receive_ns: u64,
    /// Padding to the IMU sample's size.
    pub _pad: [u64; 3],
}

const _: () = assert!(core::mem::size_of::<ProbeSample>() == 80);

shared_types::impl_stamped!(ProbeSample);

/// Pings, probe -> echo (a 500 Hz stream's QoS).
pub const PING: Topic<ProbeSample> = Topic::new(
    "claploc/probe/ping",
    "claploc/probe/ping/notify",
    Qos::STREAM,
);
/// Pongs, echo -> probe.
pub const PONG: Topic<ProbeSample> = Topic::new(
    "claploc/probe/pong",
    "claploc/probe/pong/notify",
    Qos::STREAM,
);

/// Percentiles of one latency, ns.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct LatencyStats {
    /// Samples.
    pub count: u64,
    /// Median, ns.
    pub p50_ns: u64,
    /// 90th percentile, ns.
    pub p90_ns: u64,
    /// 99th percentile, ns.
    pub p99_ns: u64,
    /// 99.9th percentile, ns.
    pub p999_ns: u64,
    /// Largest, ns.
    pub max_ns: u64,
    /// Mean, ns.
    pub mean_ns: f64,
}

impl LatencyStats {
    /// The percentiles of a histogram.
    pub fn of(h: &Histogram<u64>) -> Self {
        if h.is_empty() {
            return Self::default();
        }
        Self {
            count: h.len(),
            p50_ns: h.value_at_quantile(0.5),
            p90_ns: h.value_at_quantile(0.9),
            p99_ns: h.value_at_quantile(0.99),
            p999_ns: h.value_at_quantile(0.999),
            max_ns: h.max(),
            mean_ns: h.mean(),
        }
    }
}

/// A latency histogram from 1 ns to 60 s at 3 significant digits.
pub fn latency_histogram() -> Histogram<u64> {
    // Bounds are constants that hdrhistogram accepts (low >= 1, high >= 2 low).
    Histogram::new_with_bounds(1, 60_000_000_000, 3).expect("constant histogram bounds are valid")
}

/// The result of [`RawProbe::measure`].
#[derive(Debug, Clone, PartialEq)]
pub struct RawProbeReport {
    /// Ping rate, Hz.
    pub rate_hz: f64,
    /// Pings sent.
    pub sent: u64,
    /// Pongs received for them.
    pub answered: u64,
    /// Ping publish -> echo woken with the sample in hand.
    pub one_hop: LatencyStats,
    /// Ping publish -> pong in hand back in the probe.
    pub round_trip: LatencyStats,
    /// How late the probe's own periodic timerfd ticks woke it (against the
    /// earliest tick grid that fits them): the machine's wake-up floor, which
    /// no process chain on it can beat.
    pub timer_lateness: LatencyStats,
    /// Pongs lost to sequence gaps (should be 0).
    pub drops: u64,
    /// Probe loop deadline misses (ticks that came too late).
    pub deadline_misses: u64,
    /// Why the measurement ended early, when it did.
    pub interrupted: Option<Exit>,
}

/// The probe side: publishes pings, collects pongs.
pub struct RawProbe {
    // Ports first: they drop before the runtime's node.
    ping: Publisher<ProbeSample>,
    pong: Subscriber<ProbeSample>,
    rt: Runtime,
}

impl RawProbe {
    /// Opens the probe's ports under `prefix`.
    pub fn new(prefix: &str) -> Result<Self, RuntimeError> {
        let rt = Runtime::with_prefix("probe", prefix)?;
        Ok(Self {
            ping: rt.publisher(&PING)?,
            pong: rt.subscriber(&PONG)?,
            rt,
        })
    }

    /// Pings every 10 ms until the echo answers; `false` after `timeout`
    /// (or a shutdown request) without an answer.
    pub fn wait_for_echo(&self, timeout: Duration) -> Result<bool, RuntimeError> {
        let period = Duration::from_millis(10);
        let max_ticks = (timeout.as_millis() / period.as_millis()).max(1) as u64;
        let mut ticks = 0;
        let mut answered = false;
        self.rt.run(&[&self.pong], Some(period), |w| match w {
            Wake::Tick { .. } => {
                ticks += 1;
                if ticks > max_ticks {
                    return ControlFlow::Break(());
                }
                // A failed ping is retried on the next tick.
                let _ = self.ping.publish(&ProbeSample::default());
                ControlFlow::Continue(())
            }
            Wake::Readable(_) => ControlFlow::Continue(()),
            Wake::Input(_) => {
                let n = self.pong.drain(|_| {}).unwrap_or(0);
                if n > 0 {
                    answered = true;
                    ControlFlow::Break(())
                } else {
                    ControlFlow::Continue(())
                }
            }
        })?;
        Ok(answered)
    }

    /// Sends pings at `rate_hz` for `duration` and measures one hop and
    /// round trip. Waits 100 ms after the last ping for its pong.
    pub fn measure(
        &self,
        duration: Duration,
        rate_hz: f64,
    ) -> Result<RawProbeReport, RuntimeError> {
        let rate_hz = rate_hz.clamp(1.0, 100_000.0);
        let period = Duration::from_secs_f64(1.0 / rate_hz);
        let to_send = (duration.as_secs_f64() * rate_hz).round().max(1.0) as u64;
        let grace_ticks = (0.1 * rate_hz).ceil() as u64;
        let first_seq = self.ping.next_seq();
        let drops_before = self.pong.drops();
        let misses_before = self.rt.health().deadline_misses();
        let mut one_hop = latency_histogram();
        let mut round_trip = latency_histogram();
        let mut sent = 0u64;
        let mut answered = 0u64;
        let mut after = 0u64;
        let mut msg = ProbeSample::default();
        let period_ns = u64::try_from(period.as_nanos()).unwrap_or(u64::MAX);
        // per tick: its wake-up time minus its place on the grid (the grid's
        // origin is taken at the end as the smallest of these)
        let mut ticks: Vec<u64> = Vec::with_capacity(to_send as usize + 16);
        let mut tick_index = 0u64;
        let exit = self.rt.run(&[&self.pong], Some(period), |w| {
            match w {
                Wake::Tick { missed } => {
                    // late against the oldest tick that was due (a wake-up
                    // after `missed` whole periods is that much later)
                    ticks.push(monotonic_ns().wrapping_sub(tick_index.wrapping_mul(period_ns)));
                    tick_index += missed + 1;
                    if sent < to_send {
                        msg.header.origin_ns = 0;
                        if self.ping.publish(&msg).is_ok() {
                            sent += 1;
                        }
                    } else {
                        after += 1;
                        if answered >= sent || after > grace_ticks {
                            return ControlFlow::Break(());
                        }
                    }
                }
                Wake::Readable(_) => {}
                Wake::Input(_) => {
                    let _ = self.pong.drain(|p| {
                        let now = monotonic_ns();
                        if p.ping_seq >= first_seq && p.ping_publish_ns > 0 {
                            answered += 1;
                            one_hop.saturating_record(
                                p.echo_receive_ns.saturating_sub(p.ping_publish_ns).max(1),
                            );
                            round_trip
                                .saturating_record(now.saturating_sub(p.ping_publish_ns).max(1));
                        }
                    });
                }
            }
            ControlFlow::Continue(())
        })?;
        let mut lateness = latency_histogram();
        if let Some(origin) = ticks.iter().min() {
            for t in &ticks {
                lateness.saturating_record((t - origin).max(1));
            }
        }
        Ok(RawProbeReport {
            rate_hz,
            sent,
            answered,
            one_hop: LatencyStats::of(&one_hop),
            round_trip: LatencyStats::of(&round_trip),
            timer_lateness: LatencyStats::of(&lateness),
            drops: self.pong.drops() - drops_before,
            deadline_misses: self.rt.health().deadline_misses() - misses_before,
            interrupted: match exit {
                Exit::Stopped => None,
                other => Some(other),
            },
        })
    }
}

/// The echo side, run in its own process: answers every ping with a pong
/// until SIGINT/SIGTERM.
pub fn run_echo(prefix: &str) -> Result<Exit, RuntimeError> {
    let rt = Runtime::with_prefix("probe-echo", prefix)?;
    let ping = rt.subscriber(&PING)?;
    let pong = rt.publisher(&PONG)?;
    let exit = rt.run(&[&ping], None, |_| {
        let _ = ping.drain(|p| {
            let echo_receive_ns = monotonic_ns();
            let answer = ProbeSample {
                header: Header {
                    stamp_ns: p.header.stamp_ns,
                    origin_ns: p.header.origin_ns,
                    ..Header::default()
                },
                ping_seq: p.header.seq,
                ping_publish_ns: p.header.publish_ns,
                echo_receive_ns,
                _pad: [0; 3],
            };
            let _ = pong.publish(&answer);
        });
        ControlFlow::Continue(())
    });
    drop(pong);
    drop(ping);
    drop(rt);
    exit
}
