//! Free space: is a point inside solid geometry? The bake does not sample eye points there
//! (they would see the inside faces of a wall) and skips view cells with no free space at all.
//!
//! A point is inside when at least half of 26 fixed directions (the cube's faces, edges and
//! corners) first hit a polygon from its inside: a closed solid gives 26 of 26, a slab whose ends
//! are open still gives most, a point in a room gives none. Which side is inside comes from the
//! world's [`super::orientation::Orientation`]: the declared winding where it can be trusted,
//! else the repaired winding of every closed surface (a hit on an open surface never counts as
//! inside), so two-sided scenes with inconsistent winding are tested too.

use glam::Vec3;

use super::orientation::Side;
use crate::scene::NO_MIRROR;
use crate::world::World;

/// Share of back-face first hits at or above which a point counts as inside.
pub const INSIDE_SHARE: f32 = 0.5;

fn directions() -> impl Iterator<Item = Vec3> {
    (0..27)
        .filter(|&k| k != 13)
        .map(|k| Vec3::new((k % 3) as f32 - 1.0, ((k / 3) % 3) as f32 - 1.0, (k / 9) as f32 - 1.0).normalize())
}

/// Can the free-space test answer for this scene (some polygon with a known inside)?
pub fn free_space_testable(world: &World) -> bool {
    world.orientation.closed_polygons > 0
}

/// Is `p` inside solid geometry? Always `false` where the test cannot answer.
pub fn inside_solid(world: &World, p: Vec3) -> bool {
    if !free_space_testable(world) {
        return false;
    }
    let needed = (INSIDE_SHARE * 26.0).ceil() as u32;
    let (mut back, mut other) = (0u32, 0u32);
    for d in directions() {
        let is_back = world.bvh.closest_hit(p, d, 0.0, f32::INFINITY, NO_MIRROR).is_some_and(|hit| {
            let along = world.scene.polygon_vector_area(hit.polygon).dot(d);
            match world.orientation.side(hit.polygon) {
                Side::Outward => along > 0.0,
                Side::Inward => along < 0.0,
                Side::Unknown => false,
            }
        });
        if is_back {
            back += 1;
        } else {
            other += 1;
        }
        // Decided as soon as either side can no longer be outvoted.
        if back >= needed {
            return true;
        }
        if other > 26 - needed {
            return false;
        }
    }
    false
}

#[cfg(test)]
mod tests {
    use super::*;

    fn box_door() -> World {
        let p = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/box-door/scene.toml");
        World::load(&p, &crate::world::PrepareOptions { cache_dir: None, ..Default::default() }).unwrap()
    }

    #[test]
    fn inside_the_divider_slab_is_solid_and_the_rooms_are_free() {
        let w = box_door();
        // The divider is the slab z ∈ [4, 4.1] (open at its ends x = 0 and x = 4).
        assert!(inside_solid(&w, Vec3::new(0.7, 1.5, 4.05)));
        assert!(inside_solid(&w, Vec3::new(3.3, 2.5, 4.05)));
        assert!(!inside_solid(&w, Vec3::new(2.0, 1.5, 2.0)));
        assert!(!inside_solid(&w, Vec3::new(2.0, 1.5, 6.0)));
        // In the doorway, between the jambs: free.
        assert!(!inside_solid(&w, Vec3::new(2.0, 1.0, 4.05)));
        // Outside the building: rays hit its outer walls from behind, but many escape.
        assert!(!inside_solid(&w, Vec3::new(2.0, 1.5, -3.0)));
    }

    #[test]
    fn twenty_six_distinct_unit_directions() {
        let d: Vec<Vec3> = directions().collect();
        assert_eq!(d.len(), 26);
        assert!(d.iter().all(|v| (v.length() - 1.0).abs() < 1e-6));
    }
}
