//! The event loop in one process: periodic ticks from the timerfd, deadline
//! accounting, and health reports on their own timer.

use claploc_integration_tests::TestPrefix;
use claploc_runtime::{Exit, Runtime, Wake, topics};
use std::ops::ControlFlow;
use std::time::Duration;

#[test]
fn ticks_drive_the_step_and_overruns_count_as_deadline_misses() {
    let _turn = crate::one_module_at_a_time(module_path!());
    let prefix = TestPrefix::new("ticks");
    {
        let rt = Runtime::with_prefix("ticker", prefix.as_str()).unwrap();
        let mut ticks = 0;
        let exit = rt
            .run(&[], Some(Duration::from_millis(1)), |w| {
                assert!(matches!(w, Wake::Tick { .. }));
                ticks += 1;
                if ticks == 3 {
                    // One cycle three periods long: a miss for the overrun,
                    // and the ticks it slept through.
                    std::thread::sleep(Duration::from_millis(3));
                }
                if ticks == 6 {
                    ControlFlow::Break(())
                } else {
                    ControlFlow::Continue(())
                }
            })
            .unwrap();
        assert_eq!(exit, Exit::Stopped);
        assert_eq!(rt.health().cycles(), 6);
        assert_eq!(rt.health().period_ns(), 1_000_000, "the tick is the period");
        // >= 1 for the long cycle, >= 2 more for the ticks it slept through.
        assert!(rt.health().deadline_misses() >= 3, "{:?}", rt.health());
    }
    assert!(prefix.finish().was_clean());
}

#[test]
fn health_is_published_on_its_own_timer() {
    let _turn = crate::one_module_at_a_time(module_path!());
    let prefix = TestPrefix::new("health");
    {
        let config = rt_config::RuntimeConfig {
            prefix: prefix.as_str().to_string(),
            health_hz: 50.0,
            ..rt_config::RuntimeConfig::default()
        };
        let rt = Runtime::new("fusion", &config).unwrap();
        let health = rt.subscriber(&topics::HEALTH).unwrap();
        rt.reject(2usize);
        let mut reports = Vec::new();
        rt.run(&[&health], None, |_| {
            health.drain(|h| reports.push(*h)).unwrap();
            if reports.len() >= 2 {
                ControlFlow::Break(())
            } else {
                ControlFlow::Continue(())
            }
        })
        .unwrap();
        let last = reports.last().unwrap();
        assert_eq!(last.service_name(), "fusion");
        assert_eq!(last.rejected[2], 1);
        assert_eq!(last.period_ns, 0, "event driven, no period");
        assert!(last.rss_bytes > 0);
        assert!(reports[0].header.seq < reports[1].header.seq);
        // The first report comes before any cycle; the step then ran once
        // per report wake-up at least.
        assert!(rt.health().cycles() >= 1);
    }
    assert!(prefix.finish().was_clean());
}
