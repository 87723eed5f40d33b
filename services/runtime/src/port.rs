//! Typed ports over one [`Topic`]: a publisher that stamps and notifies, a
//! subscriber that drains and counts drops.
//!
//! Both take `&self` (counters live in `Cell`s), so a service can attach a
//! subscriber to the event loop and read it inside the loop's callback.
//! iceoryx2 `ipc` ports are not `Send`: create them on the thread that uses
//! them.

use crate::clock::monotonic_ns;
use crate::error::RuntimeError;
use crate::topics::{Message, Topic};
use core::cell::Cell;
use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher as IoxPublisher;
use iceoryx2::port::subscriber::Subscriber as IoxSubscriber;
use iceoryx2::prelude::*;
use iceoryx2::service::port_factory::event::PortFactory as EventFactory;
use iceoryx2::service::port_factory::publish_subscribe::PortFactory as PubSubFactory;
use std::rc::Rc;

/// Publishers a subscriber tracks sequence numbers for at once (more than any
/// topic's `max_publishers` except the reports, where the oldest entry is
/// replaced; a replaced publisher's next sample restarts its baseline).
const TRACKED_PUBLISHERS: usize = 16;

fn service_name(name: &str) -> Result<ServiceName, RuntimeError> {
    ServiceName::new(name).map_err(|_| RuntimeError::InvalidName {
        kind: "service",
        name: name.to_string(),
    })
}

/// Opens (or creates) the data service of `topic` with its QoS. The one
/// place where any process opens a claploc service.
pub fn open_service<T: Message>(
    node: &Node<ipc::Service>,
    topic: &Topic<T>,
) -> Result<PubSubFactory<ipc::Service, T, ()>, RuntimeError> {
    node.service_builder(&service_name(topic.name)?)
        .publish_subscribe::<T>()
        .subscriber_max_buffer_size(topic.qos.subscriber_buffer)
        .history_size(0)
        .max_publishers(topic.qos.max_publishers)
        .max_subscribers(topic.qos.max_subscribers)
        .enable_safe_overflow(true)
        .open_or_create()
        .map_err(|e| RuntimeError::Service {
            service: topic.name.to_string(),
            reason: format!("{e:?}"),
        })
}

/// Opens (or creates) the event service paired with `topic`.
pub fn open_event<T: Message>(
    node: &Node<ipc::Service>,
    topic: &Topic<T>,
) -> Result<EventFactory<ipc::Service>, RuntimeError> {
    let ports = topic.qos.max_event_ports();
    node.service_builder(&service_name(topic.notify_name)?)
        .event()
        .max_notifiers(ports)
        .max_listeners(ports)
        .open_or_create()
        .map_err(|e| RuntimeError::Service {
            service: topic.notify_name.to_string(),
            reason: format!("{e:?}"),
        })
}

fn port_error(topic: &'static str, port: &'static str) -> impl Fn(String) -> RuntimeError {
    move |reason| RuntimeError::Port {
        service: topic.to_string(),
        port,
        reason,
    }
}

/// Publishes messages of one topic: stamps the header, sends, notifies.
pub struct Publisher<T: Message> {
    topic: Topic<T>,
    service: PubSubFactory<ipc::Service, T, ()>,
    port: IoxPublisher<ipc::Service, T, ()>,
    notifier: Notifier<ipc::Service>,
    /// Shared with the runtime's lockstep progress report.
    next_seq: Rc<Cell<u64>>,
}

impl<T: Message> Publisher<T> {
    /// A publisher on `topic` for `node`.
    pub fn new(node: &Node<ipc::Service>, topic: &Topic<T>) -> Result<Self, RuntimeError> {
        let service = open_service(node, topic)?;
        let event = open_event(node, topic)?;
        let port = service
            .publisher_builder()
            .create()
            .map_err(|e| port_error(topic.name, "publisher")(format!("{e:?}")))?;
        let notifier = event
            .notifier_builder()
            .create()
            .map_err(|e| port_error(topic.notify_name, "notifier")(format!("{e:?}")))?;
        Ok(Self {
            topic: *topic,
            service,
            port,
            notifier,
            next_seq: Rc::new(Cell::new(0)),
        })
    }

    /// Copies `msg` into shared memory, stamps the header (`seq` from this
    /// publisher's counter, `publish_ns` now, `origin_ns` = `publish_ns` when
    /// it is 0, i.e. for sensor messages), sends it and wakes the readers.
    /// Returns the sequence number used. Never blocks: safe overflow lets a
    /// stalled reader lose its oldest samples instead.
    pub fn publish(&self, msg: &T) -> Result<u64, RuntimeError> {
        let transfer = |e: String| RuntimeError::Transfer {
            service: self.topic.name.to_string(),
            reason: e,
        };
        let mut sample = self
            .port
            .loan_uninit()
            .map_err(|e| transfer(format!("loan: {e:?}")))?;
        // SAFETY: `payload_mut` points to writable, properly aligned memory
        // for one `T` that `msg` does not overlap; `T: Copy` has no drop
        // glue, so the bitwise copy fully initialises it.
        let mut sample = unsafe {
            sample
                .payload_mut()
                .as_mut_ptr()
                .copy_from_nonoverlapping(msg, 1);
            sample.assume_init()
        };
        let seq = self.next_seq.get();
        let now = monotonic_ns();
        let header = sample.payload_mut().header_mut();
        header.seq = seq;
        header.publish_ns = now;
        if header.origin_ns == 0 {
            header.origin_ns = now;
        }
        sample
            .send()
            .map_err(|e| transfer(format!("send: {e:?}")))?;
        self.next_seq.set(seq.wrapping_add(1));
        self.notifier
            .notify()
            .map_err(|e| transfer(format!("notify: {e:?}")))?;
        Ok(seq)
    }

    /// The sequence number the next message gets.
    pub fn next_seq(&self) -> u64 {
        self.next_seq.get()
    }

    /// The published count, shared (the runtime's progress report reads it).
    pub(crate) fn published_counter(&self) -> Rc<Cell<u64>> {
        Rc::clone(&self.next_seq)
    }

    /// Subscribers connected to the service now (any process).
    pub fn subscriber_count(&self) -> usize {
        self.service.dynamic_config().number_of_subscribers()
    }

    /// The topic.
    pub fn topic(&self) -> &Topic<T> {
        &self.topic
    }
}

#[derive(Clone, Copy)]
struct Tracked {
    publisher: iceoryx2::identifiers::UniquePublisherId,
    last_seq: u64,
    last_use: u64,
}

/// Receives messages of one topic, counts sequence gaps per publisher as
/// drops, and owns the listener that wakes the event loop.
pub struct Subscriber<T: Message> {
    topic: Topic<T>,
    service: PubSubFactory<ipc::Service, T, ()>,
    port: IoxSubscriber<ipc::Service, T, ()>,
    /// Shared with the runtime, which wakes on it in lockstep mode.
    listener: Rc<Listener<ipc::Service>>,
    tracked: Cell<[Option<Tracked>; TRACKED_PUBLISHERS]>,
    uses: Cell<u64>,
    /// Shared with the runtime's lockstep progress report.
    received: Rc<Cell<u64>>,
    drops: Cell<u64>,
    /// Lockstep mode: the newest stamp read by any of the runtime's
    /// subscribers (the runtime's clock), advanced before each sample is
    /// handed out.
    clock: Option<Rc<Cell<u64>>>,
}

impl<T: Message> Subscriber<T> {
    /// A subscriber on `topic` for `node`, with the topic's buffer size.
    pub fn new(node: &Node<ipc::Service>, topic: &Topic<T>) -> Result<Self, RuntimeError> {
        let service = open_service(node, topic)?;
        let event = open_event(node, topic)?;
        let port = service
            .subscriber_builder()
            .buffer_size(topic.qos.subscriber_buffer)
            .create()
            .map_err(|e| port_error(topic.name, "subscriber")(format!("{e:?}")))?;
        let listener = event
            .listener_builder()
            .create()
            .map_err(|e| port_error(topic.notify_name, "listener")(format!("{e:?}")))?;
        Ok(Self {
            topic: *topic,
            service,
            port,
            listener: Rc::new(listener),
            tracked: Cell::new([None; TRACKED_PUBLISHERS]),
            uses: Cell::new(0),
            received: Rc::new(Cell::new(0)),
            drops: Cell::new(0),
            clock: None,
        })
    }

    /// Calls `f` on every sample that arrived since the last call, oldest
    /// first, and returns how many there were. Gaps in a publisher's `seq`
    /// are added to [`Subscriber::drops`]. Does not allocate.
    pub fn drain(&self, mut f: impl FnMut(&T)) -> Result<usize, RuntimeError> {
        let mut n = 0;
        loop {
            let sample = self.port.receive().map_err(|e| RuntimeError::Transfer {
                service: self.topic.name.to_string(),
                reason: format!("receive: {e:?}"),
            })?;
            let Some(sample) = sample else { break };
            self.track(
                sample.header().publisher_id(),
                sample.payload().header().seq,
            );
            if let Some(clock) = &self.clock {
                clock.set(clock.get().max(sample.payload().header().stamp_ns));
            }
            // counted before the sample is handled: a report the handler
            // triggers already includes it
            self.received.set(self.received.get() + 1);
            f(sample.payload());
            n += 1;
        }
        Ok(n)
    }

    /// Drains and returns a copy of the newest sample ("the newest frame
    /// wins"); `None` when nothing new arrived.
    pub fn latest(&self) -> Result<Option<T>, RuntimeError> {
        let mut newest = None;
        self.drain(|m| newest = Some(*m))?;
        Ok(newest)
    }

    fn track(&self, publisher: iceoryx2::identifiers::UniquePublisherId, seq: u64) {
        let mut table = self.tracked.get();
        let use_no = self.uses.get() + 1;
        self.uses.set(use_no);
        if let Some(t) = table
            .iter_mut()
            .flatten()
            .find(|t| t.publisher == publisher)
        {
            if seq > t.last_seq.wrapping_add(1) {
                self.drops
                    .set(self.drops.get() + (seq - t.last_seq.wrapping_add(1)));
            }
            // A seq at or below the last one is a restarted or replayed
            // source: it becomes the new baseline.
            t.last_seq = seq;
            t.last_use = use_no;
        } else {
            // A new publisher: its first sample is the baseline (what it sent
            // before this subscriber connected is not a drop).
            let slot = match table.iter().position(Option::is_none) {
                Some(i) => i,
                None => table
                    .iter()
                    .enumerate()
                    .min_by_key(|(_, t)| t.map_or(0, |t| t.last_use))
                    .map_or(0, |(i, _)| i),
            };
            table[slot] = Some(Tracked {
                publisher,
                last_seq: seq,
                last_use: use_no,
            });
        }
        self.tracked.set(table);
    }

    /// Publishers connected to the service now (any process; a dead
    /// process's publisher counts until its node is cleaned up).
    pub fn publisher_count(&self) -> usize {
        self.service.dynamic_config().number_of_publishers()
    }

    /// The received count, shared (the runtime's progress report reads it).
    pub(crate) fn received_counter(&self) -> Rc<Cell<u64>> {
        Rc::clone(&self.received)
    }

    /// The listener, shared (the runtime wakes on it in lockstep mode).
    pub(crate) fn listener_rc(&self) -> Rc<Listener<ipc::Service>> {
        Rc::clone(&self.listener)
    }

    /// Lockstep mode: advance `clock` to the stamp of every sample read.
    pub(crate) fn set_clock(&mut self, clock: Rc<Cell<u64>>) {
        self.clock = Some(clock);
    }

    /// Samples received since creation.
    pub fn received(&self) -> u64 {
        self.received.get()
    }

    /// Samples lost (sequence gaps) since creation.
    pub fn drops(&self) -> u64 {
        self.drops.get()
    }

    /// The listener of the paired event service (the event loop attaches it).
    pub fn listener(&self) -> &Listener<ipc::Service> {
        &self.listener
    }

    /// Consumes pending notifications without blocking, so the WaitSet does
    /// not wake again for them.
    pub fn clear_notifications(&self) {
        // A failing try_wait leaves the notification pending; the next
        // wake-up retries, so there is nothing better to do with the error.
        let _ = self.listener.try_wait(|_| {});
    }

    /// The topic.
    pub fn topic(&self) -> &Topic<T> {
        &self.topic
    }
}

/// What the event loop needs from an input, whatever its message type.
pub trait Input {
    /// The listener to attach.
    fn listener(&self) -> &Listener<ipc::Service>;
    /// Consumes pending notifications.
    fn clear_notifications(&self);
    /// Drops detected so far.
    fn drops(&self) -> u64;
}

impl<T: Message> Input for Subscriber<T> {
    fn listener(&self) -> &Listener<ipc::Service> {
        Subscriber::listener(self)
    }
    fn clear_notifications(&self) {
        Subscriber::clear_notifications(self)
    }
    fn drops(&self) -> u64 {
        Subscriber::drops(self)
    }
}
