"""RTPS on the wire, read independently of any DDS implementation.

Captures the UDP datagrams on `lo` with a raw packet socket (we are root in the private
network namespace of `scripts/netns`) and parses the RTPS header and submessages as the
OMG DDSI-RTPS 2.x specification lays them out (section 9.4). Only what the tests look at is
decoded: DATA, HEARTBEAT and ACKNACK. Also drops datagrams at random with nftables (loss on
the wire, for the repair tests).
"""

import shutil
import socket
import struct
import subprocess
import threading
import time
from dataclasses import dataclass, field

ETH_P_ALL = 0x0003

ACKNACK = 0x06
HEARTBEAT = 0x07
INFO_TS = 0x09
DATA = 0x15

HEARTBEAT_FINAL = 0x02


def seq(high, low):
    return (high << 32) | low


@dataclass
class Submessage:
    kind: int
    flags: int
    body: bytes

    @property
    def little(self):
        return bool(self.flags & 0x01)

    def _u32(self, off):
        return struct.unpack_from("<I" if self.little else ">I", self.body, off)[0]

    def _i32(self, off):
        return struct.unpack_from("<i" if self.little else ">i", self.body, off)[0]

    def _sn(self, off):
        return seq(self._i32(off), self._u32(off + 4))

    # HEARTBEAT: readerId, writerId, firstSN, lastSN, count
    # DATA: extraFlags(2), octetsToInlineQos(2), readerId, writerId, writerSN
    # ACKNACK: readerId, writerId, readerSNState(bitmapBase, numBits, bitmap), count
    # Where readerId starts; writerId follows it.
    _READER_ID_AT = {HEARTBEAT: 0, ACKNACK: 0, DATA: 4}

    @property
    def reader_id(self):
        off = self._READER_ID_AT[self.kind]
        return self.body[off : off + 4]

    @property
    def writer_id(self):
        off = self._READER_ID_AT[self.kind] + 4
        return self.body[off : off + 4]

    @property
    def final(self):
        assert self.kind == HEARTBEAT
        return bool(self.flags & HEARTBEAT_FINAL)

    @property
    def last_sn(self):
        assert self.kind == HEARTBEAT
        return self._sn(16)

    @property
    def writer_sn(self):
        assert self.kind == DATA
        return self._sn(12)

    @property
    def first_sn(self):
        assert self.kind == HEARTBEAT
        return self._sn(8)

    @property
    def count(self):
        assert self.kind == HEARTBEAT
        return self._i32(24)

    @property
    def octets_to_inline_qos(self):
        assert self.kind == DATA
        return struct.unpack_from("<H" if self.little else ">H", self.body, 2)[0]


@dataclass
class Datagram:
    t: float
    src_port: int
    dst_port: int
    vendor: bytes
    guid_prefix: bytes
    submessages: list = field(default_factory=list)


def parse_rtps(payload):
    """(vendor id, guid prefix, [Submessage]) of an RTPS message, or None if it is not one."""
    if len(payload) < 20 or payload[:4] != b"RTPS":
        return None
    vendor = payload[6:8]
    prefix = payload[8:20]
    subs = []
    off = 20
    while off + 4 <= len(payload):
        kind, flags = payload[off], payload[off + 1]
        (length,) = struct.unpack_from("<H" if flags & 1 else ">H", payload, off + 2)
        start = off + 4
        # octetsToNextHeader 0: the submessage runs to the end of the message (9.4.5.1.3).
        end = len(payload) if length == 0 else start + length
        subs.append(Submessage(kind, flags, payload[start:end]))
        off = end
    return vendor, prefix, subs


class Capture:
    """All RTPS datagrams on `lo` while the `with` block runs."""

    def __init__(self):
        self.datagrams = []
        self._stop = threading.Event()
        self._sock = socket.socket(socket.AF_PACKET, socket.SOCK_RAW, socket.htons(ETH_P_ALL))
        self._sock.bind(("lo", 0))
        self._sock.settimeout(0.05)
        self._thread = threading.Thread(target=self._run, daemon=True)

    def __enter__(self):
        self._thread.start()
        return self

    def __exit__(self, *exc):
        self._stop.set()
        self._thread.join()
        self._sock.close()

    def _run(self):
        while not self._stop.is_set():
            try:
                frame, addr = self._sock.recvfrom(65536)
            except socket.timeout:
                continue
            # On lo every frame shows twice (outgoing and incoming); keep the incoming copy.
            if addr[2] == socket.PACKET_OUTGOING:
                continue
            d = self._datagram(frame)
            if d is not None:
                self.datagrams.append(d)

    @staticmethod
    def _datagram(frame):
        # Ethernet header (14 bytes on lo), IPv4 header, UDP header (8 bytes).
        if len(frame) < 14 + 20 + 8 or frame[12:14] != b"\x08\x00":
            return None
        ip = frame[14:]
        if ip[9] != 17:  # UDP
            return None
        ihl = (ip[0] & 0x0F) * 4
        src_port, dst_port = struct.unpack_from(">HH", ip, ihl)
        parsed = parse_rtps(ip[ihl + 8 :])
        if parsed is None:
            return None
        vendor, prefix, subs = parsed
        return Datagram(time.monotonic(), src_port, dst_port, vendor, prefix, subs)


def drop_udp_at_random(percent):
    """Drop `percent` % of the UDP datagrams entering any socket of this namespace (nftables).

    Raises RuntimeError naming what is missing when nftables cannot do it here.
    """
    nft = shutil.which("nft") or "/usr/sbin/nft"
    rules = (
        "add table inet hoppy_loss\n"
        "add chain inet hoppy_loss input { type filter hook input priority 0; }\n"
        f"add rule inet hoppy_loss input meta l4proto udp numgen random mod 100 lt {percent} drop\n"
    )
    r = subprocess.run([nft, "-f", "-"], input=rules, text=True, capture_output=True)
    if r.returncode != 0:
        raise RuntimeError(f"nft could not install the loss rule: {r.stderr.strip()}")


def stop_dropping():
    nft = shutil.which("nft") or "/usr/sbin/nft"
    subprocess.run([nft, "delete", "table", "inet", "hoppy_loss"], capture_output=True)
