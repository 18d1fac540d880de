//! [`RecorderTask`]: a [`Recorder`] on its own thread behind a bounded queue.

use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::mpsc::{Receiver, SyncSender, TrySendError, sync_channel};
use std::thread::JoinHandle;

use swarmdeck_protocol::console::{Command, Event, EventKind, Severity, TelemetryFrame};

use super::{RecordError, Recorder, RecordingSummary};

/// Items the queue holds by default: about 20 s of 50 Hz telemetry.
pub const DEFAULT_QUEUE_CAPACITY: usize = 1024;

/// One thing to record.
#[derive(Debug, Clone, PartialEq)]
pub enum RecordItem {
    /// A telemetry frame (and so its poses).
    Telemetry(TelemetryFrame),
    /// A command applied at flight time `t_s` [s] to `drones`.
    Command {
        /// Flight time [s].
        t_s: f64,
        /// The drones it was applied to.
        drones: Vec<u32>,
        /// The command.
        command: Command,
    },
    /// An event.
    Event(Event),
}

/// The sending side of a [`RecorderTask`]: cheap to clone, never blocks.
///
/// When the last clone is dropped, the thread writes the rest of the queue and finishes the
/// file.
#[derive(Debug, Clone)]
pub struct RecorderSender {
    tx: SyncSender<RecordItem>,
    dropped: Arc<AtomicU64>,
}

impl RecorderSender {
    /// Queues `item` without blocking. Returns `false` when the queue was full (or the thread
    /// is gone): the item is then dropped and counted in [`RecordingSummary::dropped`].
    pub fn send(&self, item: RecordItem) -> bool {
        match self.tx.try_send(item) {
            Ok(()) => true,
            Err(TrySendError::Full(_) | TrySendError::Disconnected(_)) => {
                self.dropped.fetch_add(1, Ordering::Relaxed);
                false
            }
        }
    }

    /// Queues a telemetry frame; see [`send`](Self::send).
    pub fn send_telemetry(&self, frame: TelemetryFrame) -> bool {
        self.send(RecordItem::Telemetry(frame))
    }

    /// Queues a command applied at flight time `t_s` [s]; see [`send`](Self::send).
    pub fn send_command(&self, t_s: f64, drones: Vec<u32>, command: Command) -> bool {
        self.send(RecordItem::Command {
            t_s,
            drones,
            command,
        })
    }

    /// Queues an event; see [`send`](Self::send).
    pub fn send_event(&self, event: Event) -> bool {
        self.send(RecordItem::Event(event))
    }

    /// Items dropped so far because the queue was full.
    pub fn dropped(&self) -> u64 {
        self.dropped.load(Ordering::Relaxed)
    }
}

/// Runs a [`Recorder`] on its own std thread, fed through a bounded queue, so that an async
/// loop never waits for the disk.
///
/// Queue overflow drops items, never silently: they are counted in
/// [`RecordingSummary::dropped`], and the file gets a warning event on `/events` saying how
/// many were lost. Items the writer could not write (an invalid time, a disk error) are counted
/// in [`RecordingSummary::failed`].
#[derive(Debug)]
pub struct RecorderTask {
    handle: JoinHandle<Result<RecordingSummary, RecordError>>,
}

impl RecorderTask {
    /// Starts the writer thread with a queue of [`DEFAULT_QUEUE_CAPACITY`] items.
    pub fn spawn(recorder: Recorder) -> Result<(RecorderSender, Self), RecordError> {
        Self::spawn_with_capacity(recorder, DEFAULT_QUEUE_CAPACITY)
    }

    /// Starts the writer thread with a queue of `capacity` items (at least 1).
    pub fn spawn_with_capacity(
        recorder: Recorder,
        capacity: usize,
    ) -> Result<(RecorderSender, Self), RecordError> {
        Self::spawn_gated(recorder, capacity, None)
    }

    /// Like [`spawn_with_capacity`](Self::spawn_with_capacity); with a `gate`, the thread
    /// writes nothing until the gate is sent to or dropped (tests fill the queue this way).
    pub(crate) fn spawn_gated(
        recorder: Recorder,
        capacity: usize,
        gate: Option<Receiver<()>>,
    ) -> Result<(RecorderSender, Self), RecordError> {
        let (tx, rx) = sync_channel(capacity.max(1));
        let dropped = Arc::new(AtomicU64::new(0));
        let path = recorder.path().to_owned();
        let thread_dropped = Arc::clone(&dropped);
        let handle = std::thread::Builder::new()
            .name("recorder".to_owned())
            .spawn(move || {
                if let Some(gate) = gate {
                    let _ = gate.recv();
                }
                run(recorder, &rx, &thread_dropped)
            })
            .map_err(|source| RecordError::Io {
                what: "starting the recorder thread for",
                path,
                source,
            })?;
        Ok((RecorderSender { tx, dropped }, Self { handle }))
    }

    /// `true` once the file is finished (every sender was dropped).
    pub fn is_finished(&self) -> bool {
        self.handle.is_finished()
    }

    /// Waits until every [`RecorderSender`] is dropped and the file is finished; blocks, so
    /// from async code call it in `tokio::task::spawn_blocking`.
    pub fn join(self) -> Result<RecordingSummary, RecordError> {
        self.handle
            .join()
            .map_err(|_| RecordError::ThreadPanicked)?
    }
}

fn run(
    mut recorder: Recorder,
    rx: &Receiver<RecordItem>,
    dropped: &AtomicU64,
) -> Result<RecordingSummary, RecordError> {
    let mut failed = 0u64;
    let mut first_error: Option<String> = None;
    let mut last_t_s = 0.0f64;
    // Ends when every sender is gone and the queue is empty.
    while let Ok(item) = rx.recv() {
        let result = match &item {
            RecordItem::Telemetry(frame) => {
                last_t_s = last_t_s.max(frame.t_s);
                recorder.record_telemetry(frame)
            }
            RecordItem::Command {
                t_s,
                drones,
                command,
            } => {
                last_t_s = last_t_s.max(*t_s);
                recorder.record_command(*t_s, drones, command)
            }
            RecordItem::Event(event) => {
                last_t_s = last_t_s.max(event.t_s);
                recorder.record_event(event)
            }
        };
        if let Err(err) = result {
            failed += 1;
            first_error.get_or_insert_with(|| err.to_string());
        }
    }
    let lost = dropped.load(Ordering::Relaxed);
    if lost > 0 {
        let notice = Event {
            t_s: if last_t_s.is_finite() { last_t_s } else { 0.0 },
            drone: None,
            kind: EventKind::Notice,
            severity: Severity::Warning,
            message: format!("recorder: {lost} items dropped (queue full)"),
        };
        if let Err(err) = recorder.record_event(&notice) {
            failed += 1;
            first_error.get_or_insert_with(|| err.to_string());
        }
    }
    let mut summary = recorder.finish()?;
    summary.dropped = lost;
    summary.failed = failed;
    summary.first_error = first_error;
    Ok(summary)
}
