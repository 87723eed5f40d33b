//! The summary table at the end of a run.

use super::live::ms;
use super::observe::Observed;
use super::source::RobotSource;
use super::stats;

pub(super) struct Summary {
    pub(super) observed: Observed,
    pub(super) elapsed_s: f64,
    pub(super) scenario_end_s: f64,
    pub(super) cpu_wall_s: f64,
    pub(super) demo_ticks: u64,
    pub(super) interrupted: bool,
}

impl Summary {
    /// `view`: the live view's restarts, when it ran (its row is not in
    /// the services' total).
    pub(super) fn print(
        &self,
        restarts: &[(String, u32)],
        view: Option<u32>,
        source: &RobotSource,
    ) {
        let o = &self.observed;
        println!();
        println!(
            "summary: {:.1} s wall clock, scenario 0 .. {:.1} s of {}{}",
            self.elapsed_s,
            self.scenario_end_s.min(source.length_s),
            source.description,
            if self.interrupted {
                " (interrupted)"
            } else {
                ""
            }
        );
        println!();
        println!(
            "accuracy (claploc_eval over {} fused poses against the truth):",
            o.poses.len()
        );
        let m = claploc_eval::evaluate(&o.truth, &o.poses);
        for line in m.table().lines() {
            println!("  {line}");
        }
        let share = if o.poses.is_empty() {
            0.0
        } else {
            100.0 * o.odometry_only_poses as f64 / o.poses.len() as f64
        };
        println!("  odometry-only poses    {share:.1} %");
        println!();
        println!("latency, pose published - origin of the sample that started it (ms):");
        println!(
            "  {:<18} {:>8} {:>8} {:>8} {:>8} {:>8}",
            "", "count", "p50", "p90", "p99", "max"
        );
        for (name, l) in [
            ("landmark -> pose", &o.landmark_latency),
            ("imu -> pose", &o.imu_latency),
        ] {
            let p = l.percentiles();
            if p.count == 0 {
                println!(
                    "  {name:<18} {:>8} {:>8} {:>8} {:>8} {:>8}",
                    0, "-", "-", "-", "-"
                );
                continue;
            }
            println!(
                "  {name:<18} {:>8} {:>8.3} {:>8.3} {:>8.3} {:>8.3}",
                p.count,
                ms(p.p50),
                ms(p.p90),
                ms(p.p99),
                ms(p.max)
            );
        }
        println!();
        println!("services (Health reports; CPU and memory from /proc):");
        println!(
            "  {:<16} {:>8} {:>9} {:>8} {:>11} {:>6} {:>8} {:>7} {:>8} {:>9}",
            "service",
            "restarts",
            "cycles",
            "misses",
            "worst (ms)",
            "drops",
            "rejected",
            "CPU %",
            "RSS MB",
            "peak MB"
        );
        let tps = stats::ticks_per_second();
        let pct = |ticks: u64| 100.0 * ticks as f64 / tps / self.cpu_wall_s.max(1e-9);
        let mb = |b: u64| b as f64 / (1024.0 * 1024.0);
        let row = |name: &str, restarts: u32| {
            let h = o.health.get(name).cloned().unwrap_or_default();
            let u = o.usage.get(name).cloned().unwrap_or_default();
            println!(
                "  {name:<16} {restarts:>8} {:>9} {:>8} {:>11.3} {:>6} {:>8} {:>7.2} {:>8.1} {:>9.1}",
                h.cycles,
                h.deadline_misses,
                ms(h.worst_cycle_ns),
                h.drops,
                h.rejected,
                pct(u.ticks()),
                mb(u.rss),
                mb(u.peak_rss)
            );
            u.ticks()
        };
        let mut total_ticks = 0;
        for (name, restarts) in restarts {
            total_ticks += row(name, *restarts);
        }
        println!(
            "  {:<16} {:>8} {:>9} {:>8} {:>11} {:>6} {:>8} {:>7.2}   (of one core)",
            "all services",
            restarts.iter().map(|r| r.1).sum::<u32>(),
            "",
            "",
            "",
            "",
            "",
            pct(total_ticks)
        );
        println!(
            "  {:<16} {:>8} {:>9} {:>8} {:>11} {:>6} {:>8} {:>7.2}   (simulator + publisher + this report)",
            "demo itself",
            "",
            "",
            "",
            "",
            "",
            "",
            pct(self.demo_ticks)
        );
        if let Some(r) = view {
            row("view", r);
        }
        if let Some(c) = &o.calibration {
            println!();
            println!("camera calibration (clap-local, claploc/calibration):");
            for line in crate::cmd::calibrate::lines(c) {
                println!("  {line}");
            }
        }
        if !o.events.is_empty() {
            println!();
            println!("supervisor events:");
            for e in &o.events {
                println!("  {e}");
            }
        }
    }
}
