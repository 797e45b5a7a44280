//! `.npy` cost grid reader (`plan --cost-grid`). Invariants: no allocation beyond what the
//! header's shape and the data present justify (a tiny file claiming a huge shape is refused
//! from its header, not by running out of memory), and an accepted grid has exactly
//! nz·ny·nx values.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    // 64 MiB budget: 1 Mi voxels at 64 bytes each.
    match riskroute::npy::read_cost_grid(std::io::Cursor::new(data), 1 << 20) {
        Ok(([nz, ny, nx], values)) => {
            assert!(nz >= 1 && ny >= 1 && nx >= 1);
            assert_eq!(values.len(), nz * ny * nx);
            assert!(nz * ny * nx <= 1 << 20);
        }
        Err(e) => assert!(!e.to_string().contains('\n'), "{e:?}"),
    }
});
