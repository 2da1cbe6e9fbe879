//! The `bench` target of crates/fuzz (what it reads: see there).
#![no_main]
libfuzzer_sys::fuzz_target!(|data: &[u8]| tractive_fuzz::bench(data));
