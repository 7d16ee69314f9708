//! Live UDP reception with a bounded queue that counts what it drops.
//!
//! A [`UdpReceiver`] binds a socket and runs one thread that reads datagrams (with a read timeout, so
//! that it notices a stop request within `poll` seconds) into a queue of at most `capacity`
//! datagrams. When the queue is full the **oldest** datagram is discarded and counted in
//! [`UdpStats::dropped`]: a consumer that falls behind sees the newest data, and knows how much it
//! missed. Datagrams the kernel drops before the thread reads them cannot be counted here.

use std::collections::VecDeque;
use std::net::{SocketAddr, ToSocketAddrs, UdpSocket};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Condvar, Mutex, MutexGuard};
use std::thread::JoinHandle;
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

use crate::error::{Error, Result};

/// One received datagram.
#[derive(Debug, Clone, PartialEq)]
pub struct Datagram {
    /// The payload (at most `max_datagram` bytes; longer datagrams are cut and counted).
    pub payload: Vec<u8>,
    /// Arrival time, seconds since the Unix epoch (host clock).
    pub timestamp: f64,
    /// Sender address.
    pub source: SocketAddr,
}

/// Counters of a receiver.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct UdpStats {
    /// Datagrams read from the socket.
    pub received: u64,
    /// Datagrams discarded because the queue was full (the oldest go first).
    pub dropped: u64,
    /// Datagrams longer than `max_datagram` (their tail was cut).
    pub truncated: u64,
    /// Bytes read.
    pub bytes: u64,
    /// Datagrams waiting in the queue now.
    pub queued: u64,
}

/// Settings of [`UdpReceiver::bind`].
#[derive(Debug, Clone, PartialEq)]
pub struct UdpConfig {
    /// Queue length in datagrams (≥ 1). 1024 holds ~0.7 s of VLP-16 data packets.
    pub capacity: usize,
    /// Largest datagram kept, bytes (VLP-16 1206, RS-16 1248).
    pub max_datagram: usize,
    /// How often the thread checks for a stop request.
    pub poll: Duration,
}

impl Default for UdpConfig {
    fn default() -> Self {
        UdpConfig { capacity: 1024, max_datagram: 2048, poll: Duration::from_millis(50) }
    }
}

#[derive(Default)]
struct State {
    queue: VecDeque<Datagram>,
    stats: UdpStats,
    error: Option<String>,
    finished: bool,
}

struct Shared {
    state: Mutex<State>,
    ready: Condvar,
    stop: AtomicBool,
}

impl Shared {
    fn lock(&self) -> MutexGuard<'_, State> {
        // a poisoned lock only means a thread panicked while holding it; the data stays usable
        self.state.lock().unwrap_or_else(|p| p.into_inner())
    }
}

/// A socket read by a background thread into a bounded queue. Dropping it stops the thread.
pub struct UdpReceiver {
    shared: Arc<Shared>,
    thread: Mutex<Option<JoinHandle<()>>>,
    local: SocketAddr,
    capacity: usize,
}

impl UdpReceiver {
    /// Bind `addr` (`"HOST:PORT"`, port 0 = any free port) and start receiving.
    pub fn bind(addr: &str, config: &UdpConfig) -> Result<UdpReceiver> {
        if config.capacity == 0 {
            return Err(Error::input("capacity", "at least 1 datagram", 0));
        }
        if config.max_datagram == 0 || config.max_datagram > 65_535 {
            return Err(Error::input("max_datagram", "1 to 65535 bytes", config.max_datagram));
        }
        if config.poll.is_zero() {
            return Err(Error::input("poll", "a positive duration", "0"));
        }
        let addrs: Vec<SocketAddr> = addr
            .to_socket_addrs()
            .map_err(|e| Error::io(format!("cannot resolve UDP address {addr:?} (expected HOST:PORT)"), e))?
            .collect();
        let socket =
            UdpSocket::bind(addrs.as_slice()).map_err(|e| Error::io(format!("cannot bind UDP {addr}"), e))?;
        socket.set_read_timeout(Some(config.poll)).map_err(|e| Error::io("set UDP read timeout", e))?;
        let local = socket.local_addr().map_err(|e| Error::io("UDP local address", e))?;
        let shared = Arc::new(Shared {
            state: Mutex::new(State::default()),
            ready: Condvar::new(),
            stop: AtomicBool::new(false),
        });
        let s2 = Arc::clone(&shared);
        let (cap, max) = (config.capacity, config.max_datagram);
        let thread = std::thread::Builder::new()
            .name(format!("glassrs-udp-{}", local.port()))
            .spawn(move || receive_loop(socket, &s2, cap, max))
            .map_err(|e| Error::io("start the UDP thread", e))?;
        Ok(UdpReceiver { shared, thread: Mutex::new(Some(thread)), local, capacity: cap })
    }

    /// The bound address (tells the port chosen for port 0).
    pub fn local_addr(&self) -> SocketAddr {
        self.local
    }

    /// Queue capacity in datagrams.
    pub fn capacity(&self) -> usize {
        self.capacity
    }

    /// The next datagram, waiting at most `timeout`; `Ok(None)` on timeout or once stopped and
    /// drained. A socket error of the thread is returned once the queue is empty.
    pub fn recv_timeout(&self, timeout: Duration) -> Result<Option<Datagram>> {
        let deadline = Instant::now().checked_add(timeout);
        let mut st = self.shared.lock();
        loop {
            if let Some(d) = st.queue.pop_front() {
                st.stats.queued = st.queue.len() as u64;
                return Ok(Some(d));
            }
            if let Some(e) = st.error.take() {
                return Err(Error::io(format!("UDP {}", self.local), std::io::Error::other(e)));
            }
            if st.finished {
                return Ok(None);
            }
            let now = Instant::now();
            let left = match deadline {
                Some(d) if d > now => d - now,
                Some(_) => return Ok(None),
                None => Duration::from_secs(3600),
            };
            st = self.shared.ready.wait_timeout(st, left).unwrap_or_else(|p| p.into_inner()).0;
        }
    }

    /// Counters so far.
    pub fn stats(&self) -> UdpStats {
        let st = self.shared.lock();
        UdpStats { queued: st.queue.len() as u64, ..st.stats }
    }

    /// Stop the thread (within one poll period) and close the socket; queued datagrams stay readable.
    pub fn stop(&self) {
        self.shared.stop.store(true, Ordering::SeqCst);
        let handle = self.thread.lock().unwrap_or_else(|p| p.into_inner()).take();
        if let Some(t) = handle {
            let _ = t.join();
        }
        let mut st = self.shared.lock();
        st.finished = true;
        self.shared.ready.notify_all();
    }

    /// True while the thread runs.
    pub fn running(&self) -> bool {
        self.thread.lock().unwrap_or_else(|p| p.into_inner()).as_ref().is_some_and(|t| !t.is_finished())
    }
}

impl Drop for UdpReceiver {
    fn drop(&mut self) {
        self.stop();
    }
}

fn now_s() -> f64 {
    SystemTime::now().duration_since(UNIX_EPOCH).map(|d| d.as_secs_f64()).unwrap_or(0.0)
}

fn receive_loop(socket: UdpSocket, shared: &Shared, capacity: usize, max: usize) {
    // one byte more than kept, to detect longer datagrams
    let mut buf = vec![0u8; max + 1];
    while !shared.stop.load(Ordering::Relaxed) {
        match socket.recv_from(&mut buf) {
            Ok((n, source)) => {
                let timestamp = now_s();
                let kept = n.min(max);
                let d = Datagram { payload: buf[..kept].to_vec(), timestamp, source };
                let mut st = shared.lock();
                st.stats.received += 1;
                st.stats.bytes += n as u64;
                if n > max {
                    st.stats.truncated += 1;
                }
                if st.queue.len() >= capacity {
                    st.queue.pop_front();
                    st.stats.dropped += 1;
                }
                st.queue.push_back(d);
                drop(st);
                shared.ready.notify_one();
            }
            Err(e)
                if matches!(
                    e.kind(),
                    std::io::ErrorKind::WouldBlock
                        | std::io::ErrorKind::TimedOut
                        | std::io::ErrorKind::Interrupted
                ) => {}
            // ICMP port-unreachable echoes and similar are not fatal for a listener
            Err(e) if e.kind() == std::io::ErrorKind::ConnectionRefused => {}
            Err(e) => {
                let mut st = shared.lock();
                st.error = Some(e.to_string());
                st.finished = true;
                drop(st);
                shared.ready.notify_all();
                return;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sender() -> UdpSocket {
        UdpSocket::bind("127.0.0.1:0").unwrap()
    }

    #[test]
    fn receives_in_order_on_loopback() {
        let rx = UdpReceiver::bind("127.0.0.1:0", &UdpConfig::default()).unwrap();
        let tx = sender();
        for i in 0..20u8 {
            tx.send_to(&[i; 100], rx.local_addr()).unwrap();
        }
        for i in 0..20u8 {
            let d = rx.recv_timeout(Duration::from_secs(5)).unwrap().expect("datagram");
            assert_eq!(d.payload, vec![i; 100]);
            assert_eq!(d.source, tx.local_addr().unwrap());
        }
        assert_eq!(rx.recv_timeout(Duration::from_millis(20)).unwrap(), None);
        let s = rx.stats();
        assert_eq!((s.received, s.dropped, s.bytes, s.queued), (20, 0, 2000, 0));
    }

    #[test]
    fn overflow_drops_the_oldest_and_counts_them() {
        let cfg = UdpConfig { capacity: 8, max_datagram: 16, ..Default::default() };
        let rx = UdpReceiver::bind("127.0.0.1:0", &cfg).unwrap();
        let tx = sender();
        let sent = 50u32;
        for i in 0..sent {
            let mut p = i.to_le_bytes().to_vec();
            if i == 0 {
                p.resize(40, 0); // longer than max_datagram
            }
            tx.send_to(&p, rx.local_addr()).unwrap();
            if i % 8 == 7 {
                std::thread::sleep(Duration::from_millis(2));
            }
        }
        let t0 = Instant::now();
        while rx.stats().received < sent as u64 && t0.elapsed() < Duration::from_secs(5) {
            std::thread::sleep(Duration::from_millis(5));
        }
        let s = rx.stats();
        assert_eq!(s.received, sent as u64);
        assert_eq!(s.dropped, (sent - 8) as u64);
        assert_eq!((s.queued, s.truncated), (8, 1));
        for i in sent - 8..sent {
            let d = rx.recv_timeout(Duration::from_secs(1)).unwrap().unwrap();
            assert_eq!(d.payload, i.to_le_bytes());
        }
    }

    #[test]
    fn stop_is_prompt_and_bad_config_is_rejected() {
        let rx = UdpReceiver::bind("127.0.0.1:0", &UdpConfig::default()).unwrap();
        assert!(rx.running());
        rx.stop();
        assert!(!rx.running());
        assert_eq!(rx.recv_timeout(Duration::from_secs(10)).unwrap(), None);
        assert!(UdpReceiver::bind("127.0.0.1:0", &UdpConfig { capacity: 0, ..Default::default() }).is_err());
        assert!(matches!(UdpReceiver::bind("not an address", &UdpConfig::default()), Err(Error::Io { .. })));
        let a = UdpReceiver::bind("127.0.0.1:0", &UdpConfig::default()).unwrap();
        let busy = UdpReceiver::bind(&a.local_addr().to_string(), &UdpConfig::default());
        assert!(matches!(busy, Err(Error::Io { .. })));
    }
}
