//! The book-insertion scene: a row of standing books on the ARX's table, backed by a fixed
//! board, with a gap the robot believes is at one place and is in fact a few millimetres off;
//! the arm holds a thin book hanging below its closed fingers and pushes it into the gap along
//! +x.
//!
//! The standing books are dynamic rapier boxes, the back board and the two bookends at the row's
//! ends are fixed. A held book that misses the gap meets a neighbour's spine, which the board
//! stops, so the contact force rises with the arm's compliance until something gives: the
//! detector's stop, or the books being shoved aside and tilted. Frames as in [`crate::cup`]:
//! world = the ARX base frame, the table top at z = 0, the arm's fingers pointing down.

use nalgebra::{Isometry3, Matrix3, Rotation3, Translation3, UnitQuaternion, Vector3};
use parry3d::shape::SharedShape;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rapier3d::prelude::CoefficientCombineRule;

use crate::BoxObject;

/// One standing book of the row.
#[derive(Clone, Debug, PartialEq)]
pub struct StandingBook {
    /// Centre of the book along the row, world y, m.
    pub y_m: f64,
    /// Thickness along the row (world y), m.
    pub thickness_m: f64,
}

/// The shelf, its books and the held book.
#[derive(Clone, Debug, PartialEq)]
pub struct ShelfScene {
    /// Half extents of the held book: depth along the insertion (x), thickness (y), height (z),
    /// m.
    pub held_half_extents_m: [f64; 3],
    /// Mass of the held book, kg (it stands in the gap after release).
    pub held_mass_kg: f64,
    /// Where the held book's centre is, in the arm's tip frame (fingers pointing down).
    pub tip_from_held: Isometry3<f64>,
    /// Depth (x) of the standing books, m.
    pub book_depth_m: f64,
    /// Height of the standing books, m (below the held book's top, so the fingers pass over
    /// them).
    pub book_height_m: f64,
    /// Density of the standing books, kg/m³.
    pub book_density_kg_m3: f64,
    /// The row, ordered by y.
    pub books: Vec<StandingBook>,
    /// x of the books' front faces (their spines, facing the arm), m.
    pub front_x_m: f64,
    /// Where the gap's centre really is, world y, m.
    pub gap_y_m: f64,
    /// Where the robot believes it is, world y, m.
    pub believed_gap_y_m: f64,
    /// The gap's width, m.
    pub gap_width_m: f64,
    /// How far past the front faces the held book's front must go, m.
    pub insert_depth_m: f64,
    /// Height of the held book's bottom above the table while inserting, m.
    pub clearance_m: f64,
}

/// Friction of the books with each other and the table (paper on laminate).
const BOOK_FRICTION: f64 = 0.5;

/// The tip frame's axes → the held book's (x along the insertion = the tip's z, z up = −tip x).
fn book_axes_in_tip() -> UnitQuaternion<f64> {
    UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(Matrix3::from_columns(
        &[Vector3::z(), Vector3::y(), -Vector3::x()],
    )))
}

impl ShelfScene {
    /// The default scene: a 15 mm notebook (90 mm tall, 80 mm deep, 70 g) hanging just below
    /// the closed fingertips; a row of three books each side of a 24 mm gap (20, 24 and 18 mm
    /// thick, 100 mm deep, 80 mm tall, paper at 700 kg/m³), spines at x = 0.06 m, the gap
    /// centred at y = 0.25 m, 6 mm from where the robot believes it; insert 50 mm deep with the
    /// book 5 mm above the table.
    pub fn new() -> Self {
        Self::with_layout(
            0.25,
            0.006,
            0.024,
            &[0.020, 0.024, 0.018],
            &[0.022, 0.018, 0.020],
        )
    }

    /// A scene with the gap at `believed_y_m + offset_m`, `gap_width_m` wide, and the books'
    /// thicknesses listed outward from the gap on each side.
    pub fn with_layout(
        believed_y_m: f64,
        offset_m: f64,
        gap_width_m: f64,
        left_thickness_m: &[f64],
        right_thickness_m: &[f64],
    ) -> Self {
        let gap_y_m = believed_y_m + offset_m;
        let mut books = Vec::new();
        // 1 mm between neighbours, so that none starts in contact.
        let mut edge = gap_y_m - 0.5 * gap_width_m;
        for &t in left_thickness_m {
            books.push(StandingBook {
                y_m: edge - 0.5 * t,
                thickness_m: t,
            });
            edge -= t + 0.001;
        }
        let mut edge = gap_y_m + 0.5 * gap_width_m;
        for &t in right_thickness_m {
            books.push(StandingBook {
                y_m: edge + 0.5 * t,
                thickness_m: t,
            });
            edge += t + 0.001;
        }
        books.sort_by(|a, b| a.y_m.total_cmp(&b.y_m));
        let held_half_extents_m = [0.040, 0.0075, 0.045];
        Self {
            held_half_extents_m,
            held_mass_kg: 0.07,
            // Centre 1 mm below the fingertips (tip x = +0.005) plus the half height.
            tip_from_held: Isometry3::from_parts(
                Translation3::new(0.006 + held_half_extents_m[2], 0.0, 0.0),
                book_axes_in_tip(),
            ),
            book_depth_m: 0.10,
            book_height_m: 0.08,
            book_density_kg_m3: 700.0,
            books,
            front_x_m: 0.06,
            gap_y_m,
            believed_gap_y_m: believed_y_m,
            gap_width_m,
            insert_depth_m: 0.05,
            clearance_m: 0.005,
        }
    }

    /// The same books, gap width and belief with the gap moved to `offset_m` from where it is
    /// believed.
    pub fn with_gap_offset(&self, offset_m: f64) -> Self {
        let side = |left: bool| -> Vec<f64> {
            let mut side: Vec<&StandingBook> = self
                .books
                .iter()
                .filter(|b| (b.y_m < self.gap_y_m) == left)
                .collect();
            side.sort_by(|a, b| {
                (a.y_m - self.gap_y_m)
                    .abs()
                    .total_cmp(&(b.y_m - self.gap_y_m).abs())
            });
            side.iter().map(|b| b.thickness_m).collect()
        };
        Self::with_layout(
            self.believed_gap_y_m,
            offset_m,
            self.gap_width_m,
            &side(true),
            &side(false),
        )
    }

    /// A randomised scene from `seed`: the gap U(−12, 12) mm from where it is believed,
    /// U(22, 26) mm wide; three books each side, each U(15, 30) mm thick.
    pub fn randomized(seed: u64) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x0b00_c500_0000_0001);
        let offset = rng.random_range(-0.012..=0.012);
        let width = rng.random_range(0.022..=0.026);
        let mut side = || -> Vec<f64> { (0..3).map(|_| rng.random_range(0.015..=0.030)).collect() };
        let left = side();
        let right = side();
        Self::with_layout(0.25, offset, width, &left, &right)
    }

    /// The standing books as objects with their poses (upright, spines at `front_x_m`).
    pub fn book_objects(&self, table_top_z_m: f64) -> Vec<(BoxObject, Isometry3<f64>)> {
        self.books
            .iter()
            .enumerate()
            .map(|(i, b)| {
                let h = [
                    0.5 * self.book_depth_m,
                    0.5 * b.thickness_m,
                    0.5 * self.book_height_m,
                ];
                let mass = self.book_density_kg_m3 * 8.0 * h[0] * h[1] * h[2];
                (
                    BoxObject {
                        name: format!("book{i}"),
                        half_extents_m: h,
                        mass_kg: mass,
                        friction: BOOK_FRICTION,
                        friction_rule: CoefficientCombineRule::Average,
                    },
                    Isometry3::translation(self.front_x_m + h[0], b.y_m, table_top_z_m + h[2]),
                )
            })
            .collect()
    }

    /// The fixed parts: the back board 2 mm behind the books and a bookend 1 mm beyond each
    /// end of the row.
    pub fn fixed_objects(&self, table_top_z_m: f64) -> Vec<(BoxObject, Isometry3<f64>)> {
        let (y0, y1) = self.books.iter().fold((f64::MAX, f64::MIN), |(a, b), k| {
            (
                a.min(k.y_m - 0.5 * k.thickness_m),
                b.max(k.y_m + 0.5 * k.thickness_m),
            )
        });
        let fixed = |name: &str, h: [f64; 3]| BoxObject {
            name: name.to_owned(),
            half_extents_m: h,
            mass_kg: 1.0,
            friction: BOOK_FRICTION,
            friction_rule: CoefficientCombineRule::Average,
        };
        let hz = 0.5 * self.book_height_m;
        let back_x = self.front_x_m + self.book_depth_m + 0.002 + 0.005;
        let mid_y = 0.5 * (y0 + y1);
        let half_len = 0.5 * (y1 - y0) + 0.02;
        let end = [0.5 * self.book_depth_m, 0.005, hz];
        vec![
            (
                fixed("back board", [0.005, half_len, hz]),
                Isometry3::translation(back_x, mid_y, table_top_z_m + hz),
            ),
            (
                fixed("left bookend", end),
                Isometry3::translation(
                    self.front_x_m + end[0],
                    y0 - 0.001 - end[1],
                    table_top_z_m + hz,
                ),
            ),
            (
                fixed("right bookend", end),
                Isometry3::translation(
                    self.front_x_m + end[0],
                    y1 + 0.001 + end[1],
                    table_top_z_m + hz,
                ),
            ),
        ]
    }

    /// The held book's collision shape (book frame centred).
    pub fn held_shape(&self) -> SharedShape {
        let [hx, hy, hz] = self.held_half_extents_m;
        SharedShape::cuboid(hx as f32, hy as f32, hz as f32)
    }

    /// The held book as an object (after release it stands in the gap).
    pub fn held_object(&self) -> BoxObject {
        BoxObject {
            name: "held book".into(),
            half_extents_m: self.held_half_extents_m,
            mass_kg: self.held_mass_kg,
            friction: BOOK_FRICTION,
            friction_rule: CoefficientCombineRule::Average,
        }
    }

    /// The held book's centre height while inserting, world z, m.
    pub fn held_center_z_m(&self, table_top_z_m: f64) -> f64 {
        table_top_z_m + self.clearance_m + self.held_half_extents_m[2]
    }

    /// The held book's centre, fully inserted into a gap believed at `gap_y_m`, world.
    pub fn inserted_center_m(&self, table_top_z_m: f64, gap_y_m: f64) -> Vector3<f64> {
        Vector3::new(
            self.front_x_m + self.insert_depth_m - self.held_half_extents_m[0],
            gap_y_m,
            self.held_center_z_m(table_top_z_m),
        )
    }

    /// The tip pose (orientation `rotation`, fingers down) that puts the held book's centre at
    /// `center_m`.
    pub fn tip_for_held(
        &self,
        rotation: &UnitQuaternion<f64>,
        center_m: &Vector3<f64>,
    ) -> Isometry3<f64> {
        let r = Isometry3::from_parts(Translation3::identity(), *rotation);
        let offset = (r * self.tip_from_held).translation.vector;
        Isometry3::from_parts((center_m - offset).into(), *rotation)
    }
}

impl Default for ShelfScene {
    fn default() -> Self {
        Self::new()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cup::tilt_rad;
    use crate::{Scene, SceneConfig};

    fn scene(shelf: &ShelfScene) -> (Scene, Vec<crate::ObjectId>) {
        let mut scene = Scene::new(&SceneConfig::default()).unwrap();
        let ids = shelf
            .book_objects(0.0)
            .iter()
            .map(|(o, p)| scene.add_object(o, p).unwrap())
            .collect();
        for (o, p) in shelf.fixed_objects(0.0) {
            scene.add_fixed_object(&o, &p).unwrap();
        }
        (scene, ids)
    }

    #[test]
    fn the_row_stands_still_with_the_gap_where_it_is() {
        let shelf = ShelfScene::new();
        assert_eq!(shelf.books.len(), 6);
        let inner: Vec<_> = shelf
            .books
            .iter()
            .filter(|b| (b.y_m - shelf.gap_y_m).abs() < 0.03)
            .collect();
        assert_eq!(inner.len(), 2);
        let gap = (inner[1].y_m - 0.5 * inner[1].thickness_m)
            - (inner[0].y_m + 0.5 * inner[0].thickness_m);
        assert!((gap - shelf.gap_width_m).abs() < 1e-12, "{gap}");
        let (mut s, ids) = scene(&shelf);
        for _ in 0..500 {
            s.step();
        }
        for (id, (_, p0)) in ids.iter().zip(shelf.book_objects(0.0)) {
            let p = s.world_from_object(*id).unwrap();
            assert!((p.translation.vector - p0.translation.vector).norm() < 1e-3);
            assert!(tilt_rad(&p) < 1e-2);
        }
    }

    /// A plate pushed into a book's spine meets the board behind it: the book barely moves.
    #[test]
    fn the_board_stops_a_pushed_book() {
        let shelf = ShelfScene::new();
        let (mut s, ids) = scene(&shelf);
        let target = &shelf.books[0];
        let plate = SharedShape::cuboid(0.005, 0.005, 0.02);
        let x0 = shelf.front_x_m - 0.01;
        s.set_end_effector(plate, 0.1, &Isometry3::translation(x0, target.y_m, 0.04))
            .unwrap();
        for k in 1..=400 {
            let x = x0 + 0.02 * k as f64 * 0.001;
            s.set_ee_pose(&Isometry3::translation(x, target.y_m, 0.04))
                .unwrap();
            s.step();
        }
        let p = s.world_from_object(ids[0]).unwrap();
        let moved = p.translation.x - (shelf.front_x_m + 0.5 * shelf.book_depth_m);
        assert!(moved < 0.004, "moved {moved}");
        assert!(moved > 0.0005, "moved {moved}");
    }

    #[test]
    fn moving_the_gap_keeps_its_width_the_books_and_the_belief() {
        let a = ShelfScene::randomized(3);
        let b = a.with_gap_offset(0.004);
        assert!((b.gap_y_m - (a.believed_gap_y_m + 0.004)).abs() < 1e-12);
        assert_eq!(b.gap_width_m, a.gap_width_m);
        assert_eq!(b.believed_gap_y_m, a.believed_gap_y_m);
        let widths = |s: &ShelfScene| {
            let mut t: Vec<f64> = s.books.iter().map(|k| k.thickness_m).collect();
            t.sort_by(f64::total_cmp);
            t
        };
        assert_eq!(widths(&a), widths(&b));
        assert_eq!(a.with_gap_offset(a.gap_y_m - a.believed_gap_y_m), a);
    }

    #[test]
    fn randomized_scenes_are_seeded_and_hold_the_tip_pose() {
        let a = ShelfScene::randomized(3);
        assert_eq!(a, ShelfScene::randomized(3));
        assert_ne!(a.gap_y_m, ShelfScene::randomized(4).gap_y_m);
        assert!((a.gap_y_m - a.believed_gap_y_m).abs() <= 0.012 + 1e-12);
        let rot = UnitQuaternion::from_axis_angle(&Vector3::y_axis(), std::f64::consts::FRAC_PI_2);
        let want = a.inserted_center_m(0.0, a.gap_y_m);
        let tip = a.tip_for_held(&rot, &want);
        assert!(((tip * a.tip_from_held).translation.vector - want).norm() < 1e-12);
    }
}
