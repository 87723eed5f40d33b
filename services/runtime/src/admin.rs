//! Nodes of a prefix: creation, listing, dead-node cleanup for the
//! supervisor, and a full teardown for tests.

use crate::error::RuntimeError;
use iceoryx2::node::NodeView;
use iceoryx2::prelude::*;
use std::path::PathBuf;

/// The iceoryx2 `Config` of a prefix: the built-in defaults (no config file
/// is read, so every process of a stack agrees) with its own `global.prefix`.
pub fn iceoryx2_config(prefix: &str) -> Result<Config, RuntimeError> {
    let mut config = Config::default();
    config.global.prefix =
        FileName::new(prefix.as_bytes()).map_err(|_| RuntimeError::InvalidName {
            kind: "prefix",
            name: prefix.to_string(),
        })?;
    Ok(config)
}

/// Creates the node of a process: named `name`, resources under `prefix`,
/// iceoryx2's own signal handling disabled (the runtime handles SIGINT and
/// SIGTERM, see [`crate::shutdown`]). Creating a node also cleans up the
/// dead nodes of the prefix.
pub fn create_node(name: &str, prefix: &str) -> Result<Node<ipc::Service>, RuntimeError> {
    let config = iceoryx2_config(prefix)?;
    let node_name = NodeName::new(name).map_err(|_| RuntimeError::InvalidName {
        kind: "node",
        name: name.to_string(),
    })?;
    NodeBuilder::new()
        .name(&node_name)
        .config(&config)
        .signal_handling_mode(SignalHandlingMode::Disabled)
        .create::<ipc::Service>()
        .map_err(|e| RuntimeError::Node {
            name: name.to_string(),
            reason: format!("{e:?}"),
        })
}

/// State of a node as [`list_nodes`] reports it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum NodeLiveness {
    /// Its process runs.
    Alive,
    /// Its process died without cleaning up.
    Dead,
    /// It cannot be inspected (permissions) or is inconsistent.
    Unknown,
}

/// One node of a prefix.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct NodeEntry {
    /// The node's name (empty when unnamed or unreadable).
    pub name: String,
    /// The owning process, when known.
    pub pid: Option<i32>,
    /// Alive or dead.
    pub liveness: NodeLiveness,
}

fn details_of(view: &impl NodeView) -> (String, Option<i32>) {
    match view.details() {
        Some(d) => (d.name().as_str().to_string(), Some(d.process_id().value())),
        None => (
            String::new(),
            view.id().pid::<ipc::Service>().ok().map(|p| p.value()),
        ),
    }
}

/// The nodes of a prefix.
pub fn list_nodes(prefix: &str) -> Result<Vec<NodeEntry>, RuntimeError> {
    let config = iceoryx2_config(prefix)?;
    let mut out = Vec::new();
    Node::<ipc::Service>::list(&config, |state| {
        out.push(match &state {
            NodeState::Alive(v) => {
                let (name, pid) = details_of(v);
                NodeEntry {
                    name,
                    pid,
                    liveness: NodeLiveness::Alive,
                }
            }
            NodeState::Dead(v) => {
                let (name, pid) = details_of(v);
                NodeEntry {
                    name,
                    pid,
                    liveness: NodeLiveness::Dead,
                }
            }
            NodeState::Inaccessible(_) | NodeState::Undefined(_) => NodeEntry {
                name: String::new(),
                pid: None,
                liveness: NodeLiveness::Unknown,
            },
        });
        CallbackProgression::Continue
    })
    .map_err(|e| RuntimeError::Cleanup {
        prefix: prefix.to_string(),
        reason: format!("cannot list nodes: {e:?}"),
    })?;
    Ok(out)
}

/// Result of a dead-node cleanup.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct CleanupReport {
    /// Dead nodes whose resources were removed.
    pub cleaned: u64,
    /// Dead nodes that could not be cleaned up (permissions, or another
    /// process is cleaning them).
    pub failed: u64,
}

/// Removes the stale resources of every dead node of `node`'s prefix (the
/// supervisor calls this after a child died, before restarting it, so the
/// restarted process finds the dead one's ports released).
pub fn cleanup_dead_nodes(node: &Node<ipc::Service>) -> CleanupReport {
    let s = node.try_cleanup_dead_nodes();
    CleanupReport {
        cleaned: s.cleanups,
        failed: s.failed_cleanups,
    }
}

/// Like [`cleanup_dead_nodes`] without a node of one's own: lists the
/// prefix's nodes and removes the stale resources of the dead ones.
pub fn cleanup_dead_nodes_of_prefix(prefix: &str) -> Result<CleanupReport, RuntimeError> {
    let config = iceoryx2_config(prefix)?;
    let mut dead = Vec::new();
    Node::<ipc::Service>::list(&config, |state| {
        if let NodeState::Dead(v) = state {
            dead.push(v);
        }
        CallbackProgression::Continue
    })
    .map_err(|e| RuntimeError::Cleanup {
        prefix: prefix.to_string(),
        reason: format!("cannot list nodes: {e:?}"),
    })?;
    let mut report = CleanupReport::default();
    for v in dead {
        match v.try_remove_stale_resources() {
            Ok(()) => report.cleaned += 1,
            Err(_) => report.failed += 1,
        }
    }
    Ok(report)
}

/// Directories where iceoryx2 keeps the files of a prefix: `/dev/shm`
/// (shared memory) and its root path (node and service descriptions).
pub fn resource_dirs(prefix: &str) -> Result<Vec<PathBuf>, RuntimeError> {
    let config = iceoryx2_config(prefix)?;
    let root = PathBuf::from(config.global.root_path().as_string().to_string());
    let mut dirs = vec![PathBuf::from("/dev/shm"), root.clone()];
    dirs.push(PathBuf::from(
        config.global.service_dir().as_string().to_string(),
    ));
    dirs.push(PathBuf::from(
        config.global.node_dir().as_string().to_string(),
    ));
    Ok(dirs)
}

/// Files whose name starts with `prefix` in the iceoryx2 directories, and in
/// the per-node subdirectories of the node directory.
pub fn leftover_files(prefix: &str) -> Result<Vec<PathBuf>, RuntimeError> {
    let mut out = Vec::new();
    let mut dirs = resource_dirs(prefix)?;
    let mut i = 0;
    while i < dirs.len() {
        let dir = dirs[i].clone();
        i += 1;
        let Ok(entries) = std::fs::read_dir(&dir) else {
            continue;
        };
        for e in entries.flatten() {
            let name = e.file_name();
            let path = e.path();
            if name.to_string_lossy().starts_with(prefix) {
                out.push(path);
            } else if path.is_dir() && dir.ends_with("nodes") {
                dirs.push(path);
            }
        }
    }
    out.sort();
    out.dedup();
    Ok(out)
}

/// What [`teardown_prefix`] had to do.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct TeardownReport {
    /// Dead nodes cleaned up through the API.
    pub dead_nodes_cleaned: u64,
    /// Services removed by force through the API (nobody held them, yet they
    /// existed: a stale resource).
    pub services_removed: u64,
    /// The prefix's persistent global management segment (iceoryx2 keeps it
    /// for the life of the domain by design, so it is not a stale resource)
    /// was removed through the API.
    pub global_segment_removed: bool,
    /// Files deleted by hand as the last resort (`<prefix>*` that the API
    /// did not remove).
    pub files_deleted: Vec<PathBuf>,
}

impl TeardownReport {
    /// Nothing was stale: every process had cleaned up after itself.
    pub fn was_clean(&self) -> bool {
        self.dead_nodes_cleaned == 0 && self.services_removed == 0 && self.files_deleted.is_empty()
    }
}

/// Removes every resource of `prefix`, for test teardown once all its
/// processes have exited: dead nodes through the API, then any service that
/// still exists through the API (by force), then, as the documented last
/// resort, `<prefix>*` files left in the iceoryx2 directories. The persistent
/// global management segment of the prefix goes too (through the API), so
/// nothing of the prefix remains. Refuses while a node of the prefix is alive.
pub fn teardown_prefix(prefix: &str) -> Result<TeardownReport, RuntimeError> {
    let alive: Vec<NodeEntry> = list_nodes(prefix)?
        .into_iter()
        .filter(|n| n.liveness == NodeLiveness::Alive)
        .collect();
    if !alive.is_empty() {
        return Err(RuntimeError::Cleanup {
            prefix: prefix.to_string(),
            reason: format!("nodes are still alive: {alive:?}"),
        });
    }
    let mut report = TeardownReport {
        dead_nodes_cleaned: cleanup_dead_nodes_of_prefix(prefix)?.cleaned,
        ..TeardownReport::default()
    };
    let config = iceoryx2_config(prefix)?;
    let mut names = Vec::new();
    let listed = ipc::Service::list(&config, |details| {
        names.push(*details.static_details.name());
        CallbackProgression::Continue
    });
    if let Err(e) = listed {
        return Err(RuntimeError::Cleanup {
            prefix: prefix.to_string(),
            reason: format!("cannot list services: {e:?}"),
        });
    }
    if !names.is_empty() {
        let node = create_node("teardown", prefix)?;
        for name in &names {
            for pattern in [MessagingPattern::PublishSubscribe, MessagingPattern::Event] {
                // SAFETY: no node of the prefix is alive (checked above), so
                // no process uses the service.
                if let Ok(true) = unsafe { node.force_remove_service(name, pattern) } {
                    report.services_removed += 1;
                }
            }
        }
        drop(node);
    }
    // SAFETY: no node of the prefix is alive (checked above).
    report.global_segment_removed = matches!(
        unsafe { iceoryx2::testing::remove_global_mgmt_segment::<ipc::Service>(&config) },
        Ok(true)
    );
    for path in leftover_files(prefix)? {
        let removed = if path.is_dir() {
            std::fs::remove_dir_all(&path)
        } else {
            std::fs::remove_file(&path)
        };
        if removed.is_ok() {
            report.files_deleted.push(path);
        }
    }
    Ok(report)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn invalid_prefix_and_node_names_are_clear_errors() {
        let e = iceoryx2_config("a/b").unwrap_err();
        assert_eq!(
            e,
            RuntimeError::InvalidName {
                kind: "prefix",
                name: "a/b".to_string()
            }
        );
        assert!(e.to_string().contains("prefix name \"a/b\""), "{e}");
        let long = "x".repeat(10_000);
        assert!(matches!(
            create_node(&long, "clunit_"),
            Err(RuntimeError::InvalidName { kind: "node", .. })
        ));
    }

    #[test]
    fn an_unused_prefix_has_no_nodes_and_nothing_to_tear_down() {
        let prefix = format!("clunit{}_empty_", std::process::id());
        assert!(list_nodes(&prefix).unwrap().is_empty());
        let report = teardown_prefix(&prefix).unwrap();
        assert!(report.was_clean(), "{report:?}");
        assert!(leftover_files(&prefix).unwrap().is_empty());
    }
}
