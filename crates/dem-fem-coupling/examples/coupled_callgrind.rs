//! `n` grain–membrane steps (`CoupledMembrane::compute_contacts`) on the
//! `coupled_step` bench scene with the grains and the membrane held still, for
//! instruction counts that do not depend on the machine's load:
//!
//! ```text
//! cargo build --release -p dem-fem-coupling --example coupled_callgrind
//! RAYON_NUM_THREADS=1 valgrind --tool=callgrind target/release/examples/coupled_callgrind 1
//! RAYON_NUM_THREADS=1 valgrind --tool=callgrind target/release/examples/coupled_callgrind 21
//! ```
//!
//! The first step also builds the broad phase; the difference of the two runs
//! divided by 20 is the cost of one step without a rebuild (what the bench's
//! `grain_membrane` times). `--separate-threads=yes` splits it into the main
//! thread's sequential share and rayon's worker.

#[path = "../benches/common/coupled_scene.rs"]
mod coupled_scene;

fn main() {
    let n: usize = std::env::args()
        .nth(1)
        .map(|s| s.parse().expect("step count"))
        .unwrap_or(20);
    let (mut world, mut body) = coupled_scene::scene();
    let dt = coupled_scene::scene_time_step(&world, &body);
    world.compute_forces().unwrap();
    for _ in 0..n {
        let (p, _, _, mut sink) = world.force_sink();
        body.compute_contacts(p, dt, &mut sink).unwrap();
    }
    println!(
        "{n} steps, {} grain-membrane contacts",
        body.contacts().contacts().len()
    );
}
