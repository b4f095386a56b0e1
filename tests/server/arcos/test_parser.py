"""The resynchronising stream parser: garbage, truncation, bad checksums, any chunking, and a
fuzz run of more than 10⁶ bytes."""

import random

from hypothesis import given
from hypothesis import strategies as st

from server.arcos.framing import HEADER, Packet, StreamParser

packets = st.builds(Packet, st.integers(0, 255), st.binary(max_size=120))


def feed_chunked(parser: StreamParser, data: bytes, cuts: list[int]) -> list[Packet]:
    out, pos = [], 0
    for cut in sorted(c % (len(data) + 1) for c in cuts):
        out += parser.feed(data[pos:cut])
        pos = max(pos, cut)
    return out + parser.feed(data[pos:])


@given(st.lists(packets, max_size=20), st.lists(st.integers(0, 10_000), max_size=30))
def test_packets_come_out_whole_however_the_stream_is_split(
    sent: list[Packet], cuts: list[int]
) -> None:
    stream = b"".join(p.encode() for p in sent)
    parser = StreamParser()
    assert feed_chunked(parser, stream, cuts) == sent
    assert parser.pending == 0 and parser.stats.garbage_bytes == 0


@given(
    st.lists(st.tuples(st.binary(max_size=40), packets), max_size=15),
    st.lists(st.integers(0, 10_000), max_size=10),
)
def test_every_packet_after_garbage_is_found(
    pieces: list[tuple[bytes, Packet]], cuts: list[int]
) -> None:
    stream = b"".join(junk + p.encode() for junk, p in pieces)
    parser = StreamParser()
    got = feed_chunked(parser, stream, cuts) + parser.finish()
    assert_subsequence([p for _, p in pieces], got)
    s = parser.stats
    assert s.packet_bytes + s.garbage_bytes == len(stream) == s.bytes_in


def assert_subsequence(wanted: list[Packet], got: list[Packet]) -> None:
    it = iter(got)
    missing = [p for p in wanted if not any(p == g for g in it)]
    assert not missing, f"{len(missing)} valid packets lost, first {missing[0]}"


def test_a_bogus_header_does_not_swallow_the_packets_after_it() -> None:
    good = [Packet(0x32, bytes(range(30))), Packet(0x20, b"cfg")]
    stream = HEADER + b"\xff" + b"".join(p.encode() for p in good)  # claims 255 bytes follow
    parser = StreamParser()
    assert parser.feed(stream) == []  # waits: the claimed packet may still arrive
    assert parser.expire() == good  # the peer went quiet: give up on it, rescan
    assert parser.stats.truncated == 1


def test_bad_checksums_and_impossible_counts_are_counted() -> None:
    good = Packet(0x32, b"abc").encode()
    corrupt = bytearray(good)
    corrupt[-1] ^= 0x55
    stream = bytes(corrupt) + HEADER + b"\x01" + good
    parser = StreamParser()
    assert parser.feed(stream) == [Packet(0x32, b"abc")]
    assert parser.stats.bad_checksums == 1 and parser.stats.bad_counts == 1


def test_a_split_header_is_kept_for_the_next_read() -> None:
    data = b"\x00\x01" + Packet(5).encode()
    parser = StreamParser()
    assert parser.feed(data[:3]) == []  # ends in FA
    assert parser.feed(data[3:]) == [Packet(5)]


def mutate(rng: random.Random, data: bytes) -> bytes:
    out = bytearray(data)
    for _ in range(max(1, len(out) // 200)):
        i = rng.randrange(len(out))
        r = rng.random()
        if r < 0.4:
            out[i] ^= 1 << rng.randrange(8)
        elif r < 0.6:
            del out[i : i + rng.randrange(1, 8)]
        elif r < 0.8:
            out[i:i] = rng.randbytes(rng.randrange(1, 8))
        else:
            out[i:i] = HEADER + bytes([rng.randrange(256)])
    return bytes(out)


def test_fuzz_a_megabyte_of_random_and_mutated_streams() -> None:
    """≥ 10⁶ bytes: no exception escapes; after garbage every valid packet is still found."""
    rng = random.Random(20240601)
    total = 0
    # 1. valid packets separated by random garbage (with headers sprinkled into it)
    while total < 600_000:
        sent, chunks = [], []
        for _ in range(200):
            junk = rng.randbytes(rng.randrange(0, 60))
            if rng.random() < 0.3:
                junk += HEADER + bytes([rng.randrange(256)])
            p = Packet(rng.randrange(256), rng.randbytes(rng.randrange(0, 100)))
            sent.append(p)
            chunks += [junk, p.encode()]
        stream = b"".join(chunks)
        parser = StreamParser()
        got: list[Packet] = []
        pos = 0
        while pos < len(stream):
            step = rng.randrange(1, 700)
            got += parser.feed(stream[pos : pos + step])
            pos += step
        got += parser.finish()
        assert_subsequence(sent, got)
        total += len(stream)
    # 2. mutated valid streams and pure noise: must not raise, accounting must balance
    while total < 1_100_000:
        base = b"".join(
            Packet(rng.randrange(256), rng.randbytes(rng.randrange(0, 80))).encode()
            for _ in range(300)
        )
        stream = mutate(rng, base) if rng.random() < 0.8 else rng.randbytes(len(base))
        parser = StreamParser()
        for i in range(0, len(stream), 512):
            parser.feed(stream[i : i + 512])
        parser.finish()
        s = parser.stats
        assert s.packet_bytes + s.garbage_bytes == len(stream) and parser.pending == 0
        total += len(stream)
    assert total >= 1_000_000
