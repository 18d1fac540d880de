//! Time-bounded fuzzing of the decoders, without cargo-fuzz (which needs nightly).
//!
//! `cargo run --release -p swarmdeck-protocol --example fuzz_decode -- SECONDS [SEED]`
//!
//! Feeds [`Uplink::decode`] and [`Downlink::decode`] random byte strings, random payloads
//! behind every port/channel header, and mutations of the valid packets in the codec table
//! (bit flips, byte changes, insertions, deletions, truncation, other link bits/channels). Every
//! accepted input must re-encode to exactly its bytes (link bits normalised to `0b11`), and
//! decode again to the same packet. Prints the number of cases; exits 1 on a mismatch, and a
//! panic (exit 101) fails too. Deterministic for a seed (xorshift64*).

#[path = "../tests/common/cases.rs"]
mod cases;

use std::process::ExitCode;
use std::time::{Duration, Instant};

use swarmdeck_protocol::{Downlink, LINK_BITS_DEFAULT, Uplink};

struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_F491_4F6C_DD1D)
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n as u64) as usize
    }
    fn byte(&mut self) -> u8 {
        self.next() as u8
    }
}

fn mutate(rng: &mut Rng, input: &mut Vec<u8>) {
    for _ in 0..1 + rng.below(4) {
        match rng.below(9) {
            0 if !input.is_empty() => {
                let i = rng.below(input.len());
                input[i] ^= 1 << rng.below(8);
            }
            1 if !input.is_empty() => {
                let i = rng.below(input.len());
                input[i] = rng.byte();
            }
            2 if !input.is_empty() => {
                // Interesting values: booleans, type bytes, NULs, extremes.
                let i = rng.below(input.len());
                input[i] = [0, 1, 2, 0x7F, 0x80, 0xFF][rng.below(6)];
            }
            3 => {
                let i = rng.below(input.len() + 1);
                input.insert(i, rng.byte());
            }
            4 if !input.is_empty() => {
                input.remove(rng.below(input.len()));
            }
            5 => input.truncate(rng.below(input.len() + 1)),
            6 => input.extend((0..rng.below(4)).map(|_| rng.byte())),
            7 if !input.is_empty() => input[0] = (input[0] & 0xF0) | (rng.byte() & 0x0F),
            _ => {
                if !input.is_empty() {
                    let i = rng.below(input.len());
                    input[i] = input[i].wrapping_add(1);
                }
            }
        }
    }
}

/// Checks one input; returns a description of a failure.
fn check(input: &[u8]) -> Result<(u32, u32), String> {
    let mut expected = input.to_vec();
    if let Some(h) = expected.first_mut() {
        *h = (*h & 0xF3) | (LINK_BITS_DEFAULT << 2);
    }
    let mut accepted = (0, 0);
    if let Ok(p) = Uplink::decode_bytes(input) {
        accepted.0 = 1;
        let bytes = p.encode().to_vec();
        if bytes != expected {
            return Err(format!(
                "uplink {input:02x?} decoded to {p:?}, re-encoded to {bytes:02x?}"
            ));
        }
        match Uplink::decode_bytes(&bytes) {
            Ok(q) if q.encode().to_vec() == bytes => {}
            other => return Err(format!("uplink {input:02x?}: second decode gave {other:?}")),
        }
    }
    if let Ok(p) = Downlink::decode_bytes(input) {
        accepted.1 = 1;
        let bytes = p.encode().to_vec();
        if bytes != expected {
            return Err(format!(
                "downlink {input:02x?} decoded to {p:?}, re-encoded to {bytes:02x?}"
            ));
        }
        match Downlink::decode_bytes(&bytes) {
            Ok(q) if q.encode().to_vec() == bytes => {}
            other => {
                return Err(format!(
                    "downlink {input:02x?}: second decode gave {other:?}"
                ));
            }
        }
    }
    Ok(accepted)
}

fn main() -> ExitCode {
    let mut args = std::env::args().skip(1);
    let seconds: f64 = args
        .next()
        .map_or(10.0, |s| s.parse().expect("SECONDS must be a number"));
    let seed: u64 = args
        .next()
        .map_or(0x5EED_C0DE, |s| s.parse().expect("SEED must be an integer"));
    let corpus: Vec<Vec<u8>> = cases::cases()
        .into_iter()
        .map(|(_, _, bytes)| bytes)
        .collect();
    let mut rng = Rng(seed | 1);
    let deadline = Instant::now() + Duration::from_secs_f64(seconds);
    let (mut cases, mut up_ok, mut down_ok) = (0u64, 0u64, 0u64);
    let mut input = Vec::with_capacity(40);
    while Instant::now() < deadline {
        for _ in 0..1000 {
            input.clear();
            match rng.below(4) {
                0 => input.extend((0..rng.below(33)).map(|_| rng.byte())),
                1 => {
                    // A real header (taken from the corpus) with a random payload.
                    let header = corpus[rng.below(corpus.len())][0];
                    input.push(header);
                    input.extend((0..rng.below(31)).map(|_| rng.byte()));
                }
                _ => {
                    input.extend_from_slice(&corpus[rng.below(corpus.len())]);
                    mutate(&mut rng, &mut input);
                }
            }
            match check(&input) {
                Ok((u, d)) => {
                    up_ok += u64::from(u);
                    down_ok += u64::from(d);
                }
                Err(why) => {
                    eprintln!("MISMATCH after {cases} cases (seed {seed}): {why}");
                    return ExitCode::FAILURE;
                }
            }
            cases += 1;
        }
    }
    println!(
        "fuzz_decode: {cases} cases in {seconds} s (seed {seed}), {up_ok} decoded as uplink, {down_ok} as downlink, no mismatch"
    );
    ExitCode::SUCCESS
}
