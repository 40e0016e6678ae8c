//! Prints what belief updates and queries cost with the ARX end effector holding a 5 cm block on
//! the default grid (1 m × 1 m × 0.6 m at 1 cm).
//!
//! `cargo run --release -p copre_belief --example update_cost`

use std::time::Instant;

use copre_belief::{BeliefConfig, BeliefGrid, ContactObservation, RigidGeometry};
use copre_robot::math::{Isometry3, Vector3};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let chain = copre_robot::models::arx_l5()?;
    let last = chain.links().last().ok_or("the ARX chain has no links")?;
    let (tip, _) = RigidGeometry::from_collision_shapes(last.collisions())?;
    let block = RigidGeometry::cuboid(&Vector3::new(0.025, 0.025, 0.025))?;
    let geometry = tip.with_geometry(&block, &Isometry3::translation(0.08, 0.0, 0.0))?;
    let mut grid = BeliefGrid::new(BeliefConfig::default())?;
    // Gripper pointing down and yawed 0.3 rad, with a quarter-turn wrist roll along the path.
    let down = Vector3::new(0.0, std::f64::consts::FRAC_PI_2, 0.0);
    let start = Isometry3::new(
        Vector3::new(0.2, 0.0, 0.35),
        down + Vector3::new(0.0, 0.0, 0.3),
    );
    let end = Isometry3::new(
        Vector3::new(0.45, 0.05, 0.2),
        down + Vector3::new(0.3, 0.0, 0.3),
    );
    let path = [start, end];

    let t = Instant::now();
    let free = grid.observe_free_path(&geometry, &path)?;
    let free_ms = t.elapsed().as_secs_f64() * 1e3;

    let obs = ContactObservation::new(
        &geometry,
        end,
        end.translation.vector - start.translation.vector,
    )
    .with_force(Vector3::new(-1.0, 0.0, 0.3));
    let t = Instant::now();
    let contact = grid.observe_contact(&obs)?;
    let contact_ms = t.elapsed().as_secs_f64() * 1e3;

    let t = Instant::now();
    let occ = grid.path_occupancy(&geometry, &path)?;
    let query_ms = t.elapsed().as_secs_f64() * 1e3;

    println!(
        "geometry: {} shapes, radius {:.3} m; grid {:?} = {} cells",
        geometry.len(),
        geometry.bounding_radius_m(),
        grid.dims(),
        grid.len()
    );
    println!(
        "free path ({:.2} m): {free_ms:.1} ms, {} samples, {} tests, {} cells",
        (end.translation.vector - start.translation.vector).norm(),
        free.samples,
        free.tests,
        free.cells_touched
    );
    println!(
        "contact: {contact_ms:.1} ms, {} copies, {} tests, {} cells raised",
        contact.samples, contact.tests, contact.cells_changed
    );
    println!(
        "path query: {query_ms:.1} ms, {} cells, log P(free) {:.1} ({:+.1} vs prior)",
        occ.cells,
        occ.log_free,
        occ.log_free_vs_prior()
    );
    Ok(())
}
