//! Helpers for the integration tests (see `tests/`): a unique iceoryx2
//! prefix per test with a teardown that checks nothing was left behind, and
//! a child process driven line by line over stdin/stdout.
#![warn(missing_docs)]

use claploc_runtime::admin::{self, TeardownReport};
use shared_types::ImuSample;
use std::io::{BufRead, BufReader, Write};
use std::path::PathBuf;
use std::process::{Child, ChildStdin, Command, ExitStatus, Stdio};
use std::sync::atomic::{AtomicU32, Ordering};
use std::sync::mpsc::{Receiver, RecvTimeoutError, channel};
use std::time::{Duration, Instant};

/// How long a test waits for a child's answer before it fails (a bound
/// against hanging, not a timing assertion).
pub const ANSWER_TIMEOUT: Duration = Duration::from_secs(20);

static COUNTER: AtomicU32 = AtomicU32::new(0);

/// The sample a peer publishes as its `k`-th message (`k` = its `seq`), so
/// the receiver can check the content of every sample it gets.
pub fn test_sample(k: u64) -> ImuSample {
    let mut s = ImuSample::default();
    s.header.stamp_ns = k * 2_000_000;
    s.gyro = [k as f64, k as f64 + 0.5, -(k as f64)];
    s.accel = [0.0, 0.0, 9.81];
    s
}

/// True when `s` is [`test_sample`] of its own `seq` (after stamping).
pub fn is_test_sample(s: &ImuSample) -> bool {
    let want = test_sample(s.header.seq);
    s.gyro == want.gyro && s.accel == want.accel && s.header.stamp_ns == want.header.stamp_ns
}

/// A unique iceoryx2 prefix for one test (pid + test name + counter).
pub struct TestPrefix {
    prefix: String,
    torn_down: bool,
}

impl TestPrefix {
    /// A fresh prefix for `test`.
    pub fn new(test: &str) -> Self {
        let n = COUNTER.fetch_add(1, Ordering::SeqCst);
        let short: String = test
            .chars()
            .filter(|c| c.is_ascii_alphanumeric())
            .take(20)
            .collect();
        let prefix = format!("clt{}_{short}_{n}_", std::process::id());
        Self {
            prefix,
            torn_down: false,
        }
    }

    /// The prefix.
    pub fn as_str(&self) -> &str {
        &self.prefix
    }

    /// Removes what is left of the prefix (every process must have exited
    /// and every port and node of the test process dropped), then checks
    /// that no `<prefix>*` file remains. Returns what the teardown had to do
    /// ([`TeardownReport::was_clean`] when the processes left nothing stale).
    pub fn finish(mut self) -> TeardownReport {
        self.torn_down = true;
        let report = admin::teardown_prefix(&self.prefix)
            .unwrap_or_else(|e| panic!("teardown of {}: {e}", self.prefix));
        let left = admin::leftover_files(&self.prefix).expect("list leftovers");
        assert!(left.is_empty(), "files of {} remain: {left:?}", self.prefix);
        report
    }
}

impl Drop for TestPrefix {
    fn drop(&mut self) {
        if !self.torn_down {
            // A failed test: remove what we can, quietly.
            let _ = admin::teardown_prefix(&self.prefix);
        }
    }
}

/// A child process answering line by line.
pub struct Peer {
    child: Child,
    stdin: Option<ChildStdin>,
    lines: Receiver<String>,
    exited: Option<ExitStatus>,
}

impl Peer {
    /// Starts `program` with `args`, stdin and stdout piped, stderr inherited.
    pub fn spawn(program: &str, args: &[&str]) -> Self {
        let mut child = Command::new(program)
            .args(args)
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::inherit())
            .spawn()
            .unwrap_or_else(|e| panic!("cannot start {program}: {e}"));
        let stdout = child.stdout.take().expect("piped stdout");
        let stdin = child.stdin.take();
        let (tx, rx) = channel();
        std::thread::spawn(move || {
            for line in BufReader::new(stdout).lines() {
                let Ok(line) = line else { break };
                if tx.send(line).is_err() {
                    break;
                }
            }
        });
        Self {
            child,
            stdin,
            lines: rx,
            exited: None,
        }
    }

    /// The child's pid.
    pub fn pid(&self) -> i32 {
        self.child.id() as i32
    }

    /// Sends one command line.
    pub fn send(&mut self, line: &str) {
        let stdin = self.stdin.as_mut().expect("stdin open");
        writeln!(stdin, "{line}").expect("write to peer");
        stdin.flush().expect("flush peer stdin");
    }

    /// The next line that starts with `prefix` (earlier lines are skipped);
    /// panics after [`ANSWER_TIMEOUT`] or when the child closed stdout.
    pub fn expect(&mut self, prefix: &str) -> String {
        let deadline = Instant::now() + ANSWER_TIMEOUT;
        loop {
            let left = deadline.saturating_duration_since(Instant::now());
            match self.lines.recv_timeout(left) {
                Ok(line) if line.starts_with(prefix) => return line,
                Ok(_) => continue,
                Err(RecvTimeoutError::Timeout) => panic!("peer sent no {prefix:?} line in time"),
                Err(RecvTimeoutError::Disconnected) => {
                    panic!("peer closed its output before a {prefix:?} line")
                }
            }
        }
    }

    /// Sends `signal` to the child.
    pub fn signal(&self, signal: i32) {
        // SAFETY: kill(2) on our own child's pid.
        let rc = unsafe { libc::kill(self.pid(), signal) };
        assert_eq!(rc, 0, "kill({}, {signal})", self.pid());
    }

    /// Waits for the child to exit (panics after [`ANSWER_TIMEOUT`]).
    pub fn wait(&mut self) -> ExitStatus {
        if let Some(s) = self.exited {
            return s;
        }
        let deadline = Instant::now() + ANSWER_TIMEOUT;
        loop {
            if let Some(s) = self.child.try_wait().expect("try_wait") {
                self.exited = Some(s);
                return s;
            }
            assert!(Instant::now() < deadline, "peer did not exit in time");
            std::thread::sleep(Duration::from_millis(5));
        }
    }
}

impl Drop for Peer {
    fn drop(&mut self) {
        if self.exited.is_none() {
            let _ = self.child.kill();
            let _ = self.child.wait();
        }
    }
}

/// Parses `key=value` fields of a summary line.
pub fn field(line: &str, key: &str) -> u64 {
    line.split_whitespace()
        .find_map(|kv| kv.strip_prefix(key)?.strip_prefix('='))
        .and_then(|v| v.parse().ok())
        .unwrap_or_else(|| panic!("no {key}= in {line:?}"))
}

/// The target directory's binary `name` next to the running test binary
/// (`target/<profile>/deps/<test>` -> `target/<profile>/<name>`), for
/// binaries of other workspace packages.
pub fn workspace_binary(name: &str) -> PathBuf {
    let exe = std::env::current_exe().expect("current_exe");
    let profile_dir = exe
        .parent()
        .and_then(|deps| deps.parent())
        .expect("test binary lives in target/<profile>/deps");
    profile_dir.join(name)
}

/// Service processes, killed (SIGKILL) on drop unless stopped before.
pub struct Services {
    children: Vec<(String, Child)>,
}

impl Services {
    /// Starts `claploc-<name> --prefix P` for each of `names`.
    pub fn start(names: &[&str], prefix: &str) -> Self {
        let mut services = Self {
            children: Vec::new(),
        };
        for name in names {
            services.spawn(name, prefix, &[], Stdio::null());
        }
        services
    }

    /// Starts `claploc-<name> --prefix P <extra>` with the given stdin.
    pub fn spawn(&mut self, name: &str, prefix: &str, extra: &[&str], stdin: Stdio) -> &mut Child {
        let bin = workspace_binary(&format!("claploc-{name}"));
        assert!(
            bin.exists(),
            "{} is missing: build the workspace's binaries first (`cargo test --workspace` does)",
            bin.display()
        );
        let child = Command::new(&bin)
            .args(["--prefix", prefix])
            .args(extra)
            .stdin(stdin)
            .stdout(Stdio::null())
            .stderr(Stdio::inherit())
            .spawn()
            .unwrap_or_else(|e| panic!("cannot start {}: {e}", bin.display()));
        self.children.push((name.to_string(), child));
        &mut self.children.last_mut().expect("just pushed").1
    }

    /// The pid of service `name`.
    pub fn pid(&self, name: &str) -> i32 {
        let (_, c) = self
            .children
            .iter()
            .find(|(n, _)| n == name)
            .unwrap_or_else(|| panic!("no service {name}"));
        c.id() as i32
    }

    /// Sends `signal` to service `name`.
    pub fn signal(&self, name: &str, signal: i32) {
        // SAFETY: kill(2) on our own child's pid.
        assert_eq!(unsafe { libc::kill(self.pid(name), signal) }, 0);
    }

    /// Names of the services that exited already.
    pub fn exited(&mut self) -> Vec<String> {
        self.children
            .iter_mut()
            .filter_map(|(n, c)| c.try_wait().ok().flatten().map(|s| format!("{n}: {s}")))
            .collect()
    }

    /// SIGTERM to all, then their exit statuses.
    pub fn stop(mut self) -> Vec<(String, ExitStatus)> {
        for (_, c) in &self.children {
            // SAFETY: kill(2) on our own child's pid.
            unsafe { libc::kill(c.id() as i32, libc::SIGTERM) };
        }
        let deadline = Instant::now() + ANSWER_TIMEOUT;
        let mut out = Vec::new();
        for (name, mut c) in std::mem::take(&mut self.children) {
            let status = loop {
                if let Some(s) = c.try_wait().expect("try_wait") {
                    break s;
                }
                if Instant::now() > deadline {
                    let _ = c.kill();
                    panic!("{name} did not exit after SIGTERM");
                }
                std::thread::sleep(Duration::from_millis(5));
            };
            out.push((name, status));
        }
        out
    }
}

impl Drop for Services {
    fn drop(&mut self) {
        for (_, c) in &mut self.children {
            let _ = c.kill();
            let _ = c.wait();
        }
    }
}

/// The pid of the live node `name` under `prefix`, when one runs.
pub fn alive_pid(prefix: &str, name: &str) -> Option<i32> {
    admin::list_nodes(prefix)
        .ok()?
        .into_iter()
        .find(|n| n.name == name && n.liveness == admin::NodeLiveness::Alive)
        .and_then(|n| n.pid)
}

impl Services {
    /// Waits until every started process has its live node (named as it
    /// was started) under `prefix`: spawning returns before a service has
    /// opened its node, and a command that attaches to the stack checks
    /// for live nodes first. Panics after [`ANSWER_TIMEOUT`], naming the
    /// missing nodes and any process that exited.
    pub fn wait_alive(&mut self, prefix: &str) {
        let deadline = Instant::now() + ANSWER_TIMEOUT;
        loop {
            let missing: Vec<&str> = self
                .children
                .iter()
                .map(|(n, _)| n.as_str())
                .filter(|n| alive_pid(prefix, n).is_none())
                .collect();
            if missing.is_empty() {
                return;
            }
            let missing = missing.join(", ");
            let exited = self.exited();
            assert!(
                exited.is_empty() && Instant::now() < deadline,
                "no live node under {prefix:?} for {missing} (exited: {exited:?})"
            );
            std::thread::sleep(Duration::from_millis(10));
        }
    }
}

impl Services {
    /// Starts `cmd` (stdin and stdout to null, stderr inherited) as `name`
    /// (a process that is not a service binary: `claploc gamecontroller`).
    pub fn spawn_command(&mut self, name: &str, mut cmd: Command) {
        let child = cmd
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(Stdio::inherit())
            .spawn()
            .unwrap_or_else(|e| panic!("cannot start {name}: {e}"));
        self.children.push((name.to_string(), child));
    }

    /// SIGTERM to `name` alone; its exit status.
    pub fn stop_one(&mut self, name: &str) -> ExitStatus {
        let i = self
            .children
            .iter()
            .position(|(n, _)| n == name)
            .unwrap_or_else(|| panic!("no process {name}"));
        let (name, mut child) = self.children.remove(i);
        terminate(&mut child, &name, ANSWER_TIMEOUT)
    }
}

/// SIGTERM to `child` (`name` in the messages); its exit status once it
/// exits, or a panic (after SIGKILL) when it has not within `within`.
pub fn terminate(child: &mut Child, name: &str, within: Duration) -> ExitStatus {
    // SAFETY: kill(2) on our own child's pid.
    assert_eq!(
        unsafe { libc::kill(child.id() as i32, libc::SIGTERM) },
        0,
        "SIGTERM to {name}"
    );
    let deadline = Instant::now() + within;
    loop {
        if let Some(s) = child.try_wait().expect("try_wait") {
            return s;
        }
        if Instant::now() > deadline {
            let _ = child.kill();
            panic!("{name} did not exit after SIGTERM");
        }
        std::thread::sleep(Duration::from_millis(5));
    }
}

/// `claploc` of this build, without `$CARGO` (started by cargo it would
/// build the services).
pub fn claploc_command() -> Command {
    let mut cmd = Command::new(workspace_binary("claploc"));
    cmd.env_remove("CARGO");
    cmd
}

/// Odometry of a robot standing still at 500 Hz under `prefix`, from a
/// thread of its own until the returned guard is dropped.
pub struct StandingOdometry {
    stop: std::sync::Arc<std::sync::atomic::AtomicBool>,
    thread: Option<std::thread::JoinHandle<()>>,
}

impl StandingOdometry {
    /// Starts publishing.
    pub fn start(prefix: &str) -> Self {
        use std::sync::atomic::AtomicBool;
        let stop = std::sync::Arc::new(AtomicBool::new(false));
        let flag = stop.clone();
        let prefix = prefix.to_string();
        let thread = std::thread::spawn(move || {
            let rt = claploc_runtime::Runtime::with_prefix("robot", &prefix).unwrap();
            let odometry = rt.publisher(&claploc_runtime::topics::ODOMETRY).unwrap();
            let mut k = 1u64;
            while !flag.load(Ordering::Relaxed) {
                let mut o = shared_types::Odometry {
                    status: shared_types::odometry_status::VALID,
                    ..shared_types::Odometry::default()
                };
                o.orientation[0] = 1.0;
                o.header.stamp_ns = k * 2_000_000;
                odometry.publish(&o).unwrap();
                k += 1;
                std::thread::sleep(Duration::from_millis(2));
            }
        });
        Self {
            stop,
            thread: Some(thread),
        }
    }
}

impl Drop for StandingOdometry {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}
