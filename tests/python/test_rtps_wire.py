"""What our reliable writers put on the wire, read by an independent RTPS parser, and their
repair of lost datagrams for an independent reader (Python cyclonedds).

Runs inside the project's private network namespace (`scripts/netns`), where we are root:
the capture is a raw packet socket on `lo` and the loss is an nftables rule that drops
datagrams at random (`rtps_wire`).
"""

import collections
import time

import pytest

import ros_peers as rp
import rtps_wire as w
from hoppy_bins import binary

RELIABLE = rp.qos(reliable=True, depth=100)
# RustDDS's vendor id (DDSI-RTPS vendor ids, OMG): what our participants put in the header.
RUSTDDS_VENDOR = b"\x01\x12"


@pytest.fixture(scope="module")
def dp():
    return rp.participant(0)


def talker(rate):
    node = rp.NodeProcess(binary("interop_talker"), ["--rate", str(rate)])
    node.wait_for("READY")
    return node


def seqs_in_order(samples):
    return [int(s.position[0]) for s in samples]


def test_a_reliable_stream_asks_for_an_acknack_every_16th_sample(dp):
    node = talker(1000)
    try:
        r = rp.reader(dp, "rt/joint_states", rp.JointState, RELIABLE)
        assert len(rp.collect(r, 20, 15)) >= 20, "the reliable reader matched"
        with w.Capture() as cap:
            got = rp.collect(r, 100_000, 1.5)
    finally:
        node.stop()
    ours = [d for d in cap.datagrams if d.vendor == RUSTDDS_VENDOR]
    theirs = [d for d in cap.datagrams if d.vendor != RUSTDDS_VENDOR]
    # Per writer of ours: each DATA with the HEARTBEAT piggybacked in the same datagram.
    piggybacked = collections.defaultdict(list)  # writer id -> [(sn, final)]
    counts = collections.defaultdict(list)  # writer id -> [heartbeat count]
    for d in ours:
        data = [s for s in d.submessages if s.kind == w.DATA]
        hbs = [s for s in d.submessages if s.kind == w.HEARTBEAT]
        if len(data) == 1 and len(hbs) == 1:
            assert hbs[0].writer_id == data[0].writer_id
            assert hbs[0].last_sn == data[0].writer_sn, "the heartbeat names the sample it rides on"
            # The whole datagram as our writers build it (the direct send writes these bytes
            # field by field): source timestamp, DATA to every reader without inline QoS,
            # then the HEARTBEAT.
            assert [s.kind for s in d.submessages] == [w.INFO_TS, w.DATA, w.HEARTBEAT]
            assert len(d.submessages[0].body) == 8, "INFO_TS carries a timestamp"
            assert data[0].flags & 0x02 == 0 and data[0].octets_to_inline_qos == 16
            assert data[0].reader_id == hbs[0].reader_id == b"\0\0\0\0"
            assert len(data[0].body) % 4 == 0
            assert 1 <= hbs[0].first_sn <= hbs[0].last_sn
            piggybacked[data[0].writer_id].append((data[0].writer_sn, hbs[0].final))
            counts[data[0].writer_id].append(hbs[0].count)
    streams = {wid: v for wid, v in piggybacked.items() if len(v) >= 500}
    # /joint_states: the one topic with a matched reader (a writer sends to its readers only).
    assert len(streams) == 1, f"one 1 kHz stream, got {len(streams)}"
    for wid, samples in streams.items():
        c = counts[wid]
        assert all(b > a for a, b in zip(c, c[1:])), "heartbeat counts increase"
        asking = [sn for sn, final in samples if not final]
        assert asking, "some heartbeats still ask for an acknowledgement"
        assert all(sn % 16 == 0 for sn in asking), f"only every 16th asks: {asking[:10]}"
        assert len(asking) >= len(samples) // 16 - 1
        acknacks = sum(
            1
            for d in theirs
            for s in d.submessages
            if s.kind == w.ACKNACK and s.writer_id == wid
        )
        # Upstream RustDDS asked at every sample, so a reader sent about one ACKNACK each.
        assert 1 <= acknacks <= len(samples) // 8, (wid.hex(), acknacks, len(samples))
    seqs = seqs_in_order(got)
    assert len(seqs) >= 500
    assert seqs == list(range(seqs[0], seqs[0] + len(seqs))), "every sample, in order"


@pytest.mark.parametrize("percent", [5, 20])
def test_a_reliable_cyclone_reader_gets_every_sample_through_datagram_loss(dp, percent):
    # The talker's writers keep the last 5 samples (`SENSOR_STREAM`): at 50 Hz a lost sample
    # stays repairable for 100 ms. (At 1 kHz, 5 ms: what is lost and not repaired within five
    # samples is gone, as KeepLast(5) defines.)
    node = talker(50)
    try:
        r = rp.reader(dp, "rt/joint_states", rp.JointState, RELIABLE)
        assert len(rp.collect(r, 20, 15)) >= 20, "the reliable reader matched"
        rp.take_valid(r, 1000)
        w.drop_udp_at_random(percent)
        try:
            with w.Capture() as cap:
                got = rp.collect(r, 100_000, 4.0)
        finally:
            w.stop_dropping()
        # Whatever was in flight when the loss stopped is repaired now.
        time.sleep(0.5)
        got += rp.take_valid(r, 1000)
    finally:
        node.stop()
    seqs = seqs_in_order(got)
    assert len(seqs) >= 150, len(seqs)
    missing = sorted(set(range(seqs[0], seqs[-1] + 1)) - set(seqs))
    assert not missing, f"{len(missing)} samples never arrived, first {missing[:5]}"
    assert seqs == sorted(seqs) and len(set(seqs)) == len(seqs), "in order, no duplicates"
    # The loss was real: the stream had gaps the reader asked to be filled (an ACKNACK with
    # missing sequence numbers is a NACK) and the writer sent those samples again.
    sent = collections.Counter(
        (s.writer_id, s.writer_sn)
        for d in cap.datagrams
        if d.vendor == RUSTDDS_VENDOR
        for s in d.submessages
        if s.kind == w.DATA
    )
    assert any(n > 1 for n in sent.values()), "some samples were sent again (repaired)"
