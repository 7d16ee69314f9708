"""Live UDP on loopback only (127.0.0.1): real VLP-16 packets taken from a capture of the shared data,
sent over a socket, received by the Rust thread; the queue's drop counter; frames via the decoder."""

import socket
import struct
import time

import glassrs
import pytest
from conftest import data_path
from glassrs._core import UdpReceiver

SMALL = ("vlp16_pcap_small", "rust-lidar-utils_velodyne_vlp16.pcap")


def udp_payloads(path, port=2368):
    """UDP payloads to `port` from a classic little-endian Ethernet/IPv4 pcap (a test-side reader)."""
    data = path.read_bytes()
    assert data[:4] == b"\xd4\xc3\xb2\xa1"
    out, off = [], 24
    while off + 16 <= len(data):
        incl = struct.unpack_from("<I", data, off + 8)[0]
        pkt = data[off + 16 : off + 16 + incl]
        off += 16 + incl
        ihl = (pkt[14] & 0x0F) * 4
        udp = 14 + ihl
        if pkt[23] == 17 and struct.unpack_from(">H", pkt, udp + 2)[0] == port:
            out.append(pkt[udp + 8 :])
    return out


def send_paced(payloads, addr, every=10, pause=0.002):
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        for i, p in enumerate(payloads):
            s.sendto(p, addr)
            if i % every == every - 1:
                time.sleep(pause)


def wait_received(rx, n, limit=10.0):
    t0 = time.monotonic()
    while rx.stats["received"] < n and time.monotonic() - t0 < limit:
        time.sleep(0.01)


def test_real_packets_arrive_intact():
    pkts = udp_payloads(data_path(*SMALL))
    assert len(pkts) == 84 and all(len(p) == 1206 for p in pkts)  # 84 data packets (README)
    with UdpReceiver("127.0.0.1:0") as rx:
        send_paced(pkts, rx.local_addr)
        got = [rx.recv(timeout=5.0) for _ in pkts]
        assert [g[0] for g in got] == pkts
        assert all(g[1] > 1e9 for g in got)  # host arrival time, s since the epoch
        assert rx.recv(timeout=0.05) is None
        s = rx.stats
        assert (s["received"], s["dropped"], s["bytes"]) == (84, 0, 84 * 1206)
    assert not rx.running


def test_overflow_drops_the_oldest_and_counts_them():
    pkts = udp_payloads(data_path(*SMALL))
    with UdpReceiver("127.0.0.1:0", capacity=16) as rx:
        send_paced(pkts, rx.local_addr)
        wait_received(rx, len(pkts))
        s = rx.stats
        assert s["received"] == 84
        assert s["dropped"] == 84 - 16 and s["queued"] == 16
        rest = [rx.recv(timeout=1.0)[0] for _ in range(16)]
        assert rest == pkts[-16:]


def test_bad_receiver_arguments():
    with pytest.raises(glassrs.InputError, match="capacity"):
        UdpReceiver("127.0.0.1:0", capacity=0)
    with pytest.raises(glassrs.SourceError, match="resolve"):
        UdpReceiver("no-port-here")
    with UdpReceiver("127.0.0.1:0") as a, pytest.raises(glassrs.SourceError, match="bind"):
        UdpReceiver("{}:{}".format(*a.local_addr))
    with pytest.raises(glassrs.InputError, match="udp://HOST:PORT"):
        glassrs.io.udp.parse_udp_url("udp://127.0.0.1")
