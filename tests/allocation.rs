//! The render loop allocates nothing per band, packet or pixel: what a
//! render allocates (the film, the thread pool, each thread's candidate
//! lists, kept from band to band) does not grow with the image. Counted
//! with dhat's heap profiler in testing mode, one test in a binary of its
//! own (the profiler is the process's allocator).

use sphere::engine::{self, Culling, Precision};
use sphere::{RenderOptions, Scene, Settings, render};

#[global_allocator]
static ALLOC: dhat::Alloc = dhat::Alloc;

#[test]
fn a_render_of_eight_times_the_rows_allocates_no_more_blocks() {
    let _profiler = dhat::Profiler::builder().testing().build();
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/showcase.json");
    let scene = Scene::load(&path).unwrap();
    let mut failures = Vec::new();
    for e in engine::engines() {
        let cullings =
            if e.culls() { vec![Culling::Off, Culling::Exact, Culling::Bounded] } else { vec![Culling::Off] };
        for culling in cullings {
            for precision in [Precision::F64, Precision::F32] {
                let options = RenderOptions {
                    engine: e.name().into(),
                    precision,
                    culling,
                    threads: Some(1),
                    ..Default::default()
                };
                let blocks = |height: u32| {
                    let settings = Settings { width: 40, height, ..scene.settings.clone() };
                    let before = dhat::HeapStats::get().total_blocks;
                    render(&scene, &settings, &options, &|_| {}).unwrap();
                    dhat::HeapStats::get().total_blocks - before
                };
                // The first render also fills what is made once per process.
                blocks(8);
                let (few, many) = (blocks(8), blocks(64));
                // 56 more rows are at least 14 more bands (a band is one
                // tile high, at most 4 rows): an allocation per band would
                // add at least 14 blocks. The counts may differ by a few
                // without one: a list that outgrows its capacity is
                // reallocated (a block to dhat), and how often depends on
                // the largest list the rays need.
                if many >= few + 14 {
                    failures.push(format!(
                        "{} {} culling {}: {few} blocks for 8 rows, {many} for 64",
                        e.name(),
                        precision.name(),
                        culling.name()
                    ));
                }
            }
        }
    }
    assert!(failures.is_empty(), "allocations grow with the image: {failures:#?}");
}
