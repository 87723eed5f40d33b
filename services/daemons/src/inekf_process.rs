//! `claploc-inekf`: the 500 Hz contact-aided InEKF as a process.
//!
//! Steps [`claploc_inekf::Inekf`] on every IMU sample of `claploc/imu` and
//! every kinematics message of `claploc/kinematics`, and publishes
//! `Odometry` on `claploc/odometry` after each accepted IMU sample (header
//! `stamp_ns` and `origin_ns` of that sample). The filter starts at the
//! identity: its odometry frame is its own, only increments matter. The
//! first message after a start (and after a resync) carries
//! `odometry_status::REINITIALISED`: readers re-anchor instead of taking the
//! jump to the new frame as motion.
//!
//! Order as in the offline run: a kinematics message corrects the state at
//! the IMU sample of its own time. One that arrives before that sample is
//! held (up to [`HELD_KINEMATICS`]) and applied right after it; one that
//! arrives after it is applied at once (the next odometry shows it).
//!
//! `Health::rejected` codes: the [`RejectReason`] codes (the filter's, then
//! the service's `HeldQueueFull` and `SourceRestarted`). Exits 0 on
//! SIGINT/SIGTERM, 2 with a one-line message when it cannot start.

use clap::Parser;
use claploc_inekf::{FootMeasurement, ImuHold, Inekf, RejectReason};
use claploc_runtime::service::{self, ServiceArgs, ServiceError, ThinnedLog};
use claploc_runtime::{Runtime, Wake, topics};
use shared_types::queue::BoundedQueue;
use shared_types::stamp::seconds;
use shared_types::{MAX_FEET, Odometry, odometry_status};
use std::ops::ControlFlow;
use std::process::ExitCode;
use std::time::Duration;

const NAME: &str = "inekf";
/// The IMU period: a cycle longer than this is a deadline miss.
const PERIOD: Duration = Duration::from_millis(2);
/// Kinematics messages held while waiting for the IMU sample of their time:
/// as many as the kinematics subscriber buffers. After a stall both streams
/// arrive as one backlog, and the kinematics waiting in the buffer are all
/// drained before the first IMU sample of the backlog is stepped; a queue of
/// 16 dropped the stall's contact corrections (642 after a 0.4 s stall).
const HELD_KINEMATICS: usize = topics::KINEMATICS.qos.subscriber_buffer;
/// IMU samples in a row going backwards before the source counts as
/// restarted (0.1 s at 500 Hz; a single stray old sample is only rejected).
const RESYNC_AFTER_SAMPLES: u32 = 50;

/// The contact-aided InEKF of claploc.
#[derive(Parser, Debug)]
#[command(name = "claploc-inekf", version)]
struct Args {
    #[command(flatten)]
    service: ServiceArgs,
}

/// The process: parses its command line (its first item is the program's
/// name), runs until SIGINT/SIGTERM.
pub fn main_from(command_line: impl IntoIterator<Item = std::ffi::OsString>) -> ExitCode {
    service::main_from("claploc-inekf", command_line, run)
}

#[derive(Clone, Copy, Default)]
struct HeldKinematics {
    t: f64,
    feet: [FootMeasurement; MAX_FEET],
    n: usize,
}

/// Everything the loop's callback changes.
struct Service {
    filter: Inekf,
    /// Kinematics newer than the filter, in arrival order (the oldest
    /// dropped when full).
    held: Box<BoundedQueue<HeldKinematics, HELD_KINEMATICS>>,
    have_imu: bool,
    backwards_in_row: u32,
    reinitialised: bool,
    out: Odometry,
}

impl Service {
    fn count(rt: &Runtime, r: Result<impl Sized, RejectReason>) {
        if let Err(r) = r {
            rt.reject(r);
        }
    }

    fn kinematics(&mut self, rt: &Runtime, msg: &shared_types::LegKinematics) {
        if msg.count as usize > MAX_FEET {
            rt.reject(RejectReason::TooManyFeet);
            return;
        }
        let mut k = HeldKinematics {
            t: seconds(msg.header.stamp_ns),
            n: msg.feet().len(),
            ..HeldKinematics::default()
        };
        for (dst, src) in k.feet.iter_mut().zip(msg.feet()) {
            match FootMeasurement::from_message(src) {
                Ok(f) => *dst = f,
                Err(r) => {
                    rt.reject(r);
                    return;
                }
            }
        }
        if self.have_imu && k.t <= self.filter.time() {
            Self::count(rt, self.filter.kinematics(k.t, &k.feet[..k.n]));
            return;
        }
        if !self.held.push(k) {
            rt.reject(RejectReason::HeldQueueFull);
        }
    }

    /// Applies the held kinematics up to the filter's time, in arrival order.
    fn apply_held(&mut self, rt: &Runtime) {
        let now = self.filter.time();
        let filter = &mut self.filter;
        self.held.take_where(
            |k| k.t <= now,
            |k| Self::count(rt, filter.kinematics(k.t, &k.feet[..k.n])),
        );
    }

    /// One IMU sample; `true` when odometry should be published.
    fn imu(&mut self, rt: &Runtime, s: &shared_types::ImuSample) -> bool {
        let t = seconds(s.header.stamp_ns);
        match self.filter.imu(t, s.gyro, s.accel) {
            Ok(_) => {}
            // not integrated, but the integration restarts at this sample:
            // the state is still valid at the sample's time
            Err(RejectReason::ImuGap) => rt.reject(RejectReason::ImuGap),
            Err(RejectReason::ImuOutOfOrder) => {
                rt.reject(RejectReason::ImuOutOfOrder);
                self.backwards_in_row += 1;
                if self.backwards_in_row < RESYNC_AFTER_SAMPLES {
                    return false;
                }
                let (r, v, p) = (
                    *self.filter.rotation(),
                    *self.filter.velocity(),
                    *self.filter.position(),
                );
                Self::count(rt, self.filter.reset_state(&r, &v, &p));
                rt.reject(RejectReason::SourceRestarted);
                self.held.clear();
                self.reinitialised = true;
                Self::count(rt, self.filter.imu(t, s.gyro, s.accel));
            }
            Err(r) => {
                rt.reject(r);
                return false;
            }
        }
        self.backwards_in_row = 0;
        self.have_imu = true;
        self.apply_held(rt);
        self.filter.odometry().fill_message(&mut self.out);
        if std::mem::take(&mut self.reinitialised) {
            self.out.status |= odometry_status::REINITIALISED;
        }
        self.out.header.stamp_ns = s.header.stamp_ns;
        self.out.header.origin_ns = s.header.origin_ns;
        true
    }
}

fn run(args: Args) -> Result<(), ServiceError> {
    let config = args.service.load()?;
    let inekf = rt_config::Valid::new(config.inekf.clone())?;
    let filter = Inekf::new(&inekf, ImuHold::Previous);
    let rt = Runtime::new(NAME, &config.runtime)?.with_period(PERIOD);
    let imu = rt.subscriber(&topics::IMU)?;
    let kinematics = rt.subscriber(&topics::KINEMATICS)?;
    let odometry = rt.publisher(&topics::ODOMETRY)?;
    let mut service = Service {
        filter,
        held: Box::default(),
        have_imu: false,
        backwards_in_row: 0,
        // a new process starts a new odometry frame: say so on the first message
        reinitialised: true,
        out: Odometry::default(),
    };
    let mut publish_errors = ThinnedLog::new(NAME, "publish");
    let mut read_errors = ThinnedLog::new(NAME, "read");

    let exit = rt.run(&[&imu, &kinematics], None, |wake| {
        if let Wake::Input(_) = wake {
            // kinematics first, and again before every IMU sample: a
            // message of the same instant as an IMU sample is published
            // before it and must be held before that sample is stepped.
            // A backlog (after a stall) is still arriving while it is
            // drained; kinematics read only once up front would come in
            // after the IMU samples of their time and correct a later state.
            let mut k = kinematics.drain(|m| service.kinematics(&rt, m)).map(|_| ());
            let i = imu.drain(|s| {
                if let Err(e) = kinematics.drain(|m| service.kinematics(&rt, m)) {
                    k = Err(e);
                }
                if service.imu(&rt, s)
                    && let Err(e) = odometry.publish(&service.out)
                {
                    publish_errors.error(&e);
                }
            });
            for e in [k.err(), i.err()].into_iter().flatten() {
                read_errors.error(&e);
            }
        }
        ControlFlow::Continue(())
    })?;
    tracing::info!(
        "{NAME}: leaving ({exit:?}); rejected: {}",
        service.filter.counters()
    );
    Ok(())
}
