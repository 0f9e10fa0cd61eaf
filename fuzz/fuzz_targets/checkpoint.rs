//! The checkpoint reader: framing (`parse`) and the payload decoder
//! (`State::decode`, without the checksum in front of it). Any bytes give a
//! state or an error, never a panic or a huge allocation.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let _ = grainbox::sim::checkpoint::parse(data);
    let _ = grainbox::sim::checkpoint::State::decode(data);
});
