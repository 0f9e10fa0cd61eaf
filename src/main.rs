//! The `grainbox` binary: the library's command line.

/// Transparent huge pages for the large blocks (contact table, lists):
/// fewer TLB misses in samples of 10⁵ particles
/// ([`grainbox::core::huge_pages`]). A library user chooses their own
/// allocator; the binary built without the `huge-pages` feature uses the
/// system's.
#[cfg(feature = "huge-pages")]
#[global_allocator]
static ALLOC: grainbox::core::huge_pages::HugePageAlloc = grainbox::core::huge_pages::HugePageAlloc;

fn main() -> std::process::ExitCode {
    grainbox::cli::main()
}
