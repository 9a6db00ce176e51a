//! The moving walls' pose table: a row of poses for each step of a
//! submission, written before the submission from the poses the host
//! computes in f64 (dem-core `physics::wall_motion`).

use super::Run;
use crate::device::Gpu;
use crate::layout::{WallPose, WallPoses};
use crate::stages::STEPS_PER_SUBMIT;
use dem_core::model::Model;
use dem_core::physics::wall_motion::WallMotion;

/// The moving walls, in wall order: their motions (column k of the pose table).
pub(super) fn moving_walls(model: &Model) -> Vec<WallMotion> {
    model.walls.iter().filter_map(|w| w.motion).collect()
}

/// Bytes of the pose table: the head, and a row of poses for each step a
/// submission may hold, a force evaluation first (one unused pose without moving walls).
pub(super) fn wall_poses_bytes(model: &Model) -> u64 {
    let rows = (STEPS_PER_SUBMIT + 1) * moving_walls(model).len() as u64;
    (std::mem::size_of::<WallPoses>() + std::mem::size_of::<WallPose>() * rows.max(1) as usize)
        as u64
}

/// The moving walls' poses at steps `first` ..= `last`, row by row: each at
/// t = step dt in f64 (the CPU's `time()`), in f32 as the CPU's f32 backend
/// holds it (`WallMotion::pose_in`), with its quaternion (`WallPose::of`).
pub(crate) fn wall_pose_rows(model: &Model, first: u64, last: u64) -> Vec<WallPose> {
    let motions = moving_walls(model);
    (first..=last)
        .flat_map(|step| {
            let t = step as f64 * model.time_step;
            motions
                .iter()
                .map(move |m| WallPose::of(&m.pose_in::<f32>(t)))
        })
        .collect()
}

/// Writes the poses of steps `first` ..= `first + steps` into the pose table,
/// before a submission of `steps` steps starting at step `first` (its force
/// evaluation, if any, at `first`; step k's forces at `first + k`). Nothing
/// without moving walls.
pub(crate) fn write_wall_poses(gpu: &Gpu, run: &Run, model: &Model, first: u64, steps: u64) {
    let moving = moving_walls(model).len();
    if moving == 0 {
        return;
    }
    debug_assert!(steps <= STEPS_PER_SUBMIT);
    let head = WallPoses {
        first_step: first as u32,
        moving: moving as u32,
        _pad: [0; 2],
    };
    let mut bytes = bytemuck::bytes_of(&head).to_vec();
    bytes.extend_from_slice(bytemuck::cast_slice(&wall_pose_rows(
        model,
        first,
        first + steps,
    )));
    gpu.queue.write_buffer(&run.buffers.wall_poses, 0, &bytes);
}

#[cfg(test)]
mod tests {
    use super::super::walls::wall_elements;
    use super::*;

    /// The pose table holds, row by row from the first step, each moving wall
    /// (in wall order) at t = step dt; a fixed wall's elements point at no column.
    #[test]
    fn the_pose_table_is_each_moving_wall_at_each_steps_time() {
        let model = Model::parse(
            r#"Scene(name: "t", gravity: (0, 0, -9.81), time_step: 1e-4, end_time: 1,
            materials: [Material(name: "m", density: 1000, restitution: 0.5, friction: 0.5,
                wall_friction: 0.5, stiffness: Normal(1e4))],
            particles: [Particle(shape: Sphere(radius: 0.01), material: "m", position: (0, 0, 0.5))],
            walls: [
                (shape: Plane(point: (0, 0, 0), normal: (0, 0, 1)),
                    motion: Some(Vibrate(direction: (0, 0, 1), amplitude: 0.001, frequency: 20))),
                (shape: Plane(point: (1, 0, 0), normal: (-1, 0, 0))),
                (shape: Polygon(vertices: [(-1, -1, 1), (1, -1, 1), (0, 1, 1)]),
                    motion: Some(Rotate(axis_point: (0, 0, 1), axis: (0, 0, 1), rate: 3))),
            ])"#,
            "t",
        )
        .unwrap();
        let (walls, _) = wall_elements(&model);
        assert_eq!(walls.iter().map(|w| w.pose).collect::<Vec<_>>(), [1, 0, 2]);
        let rows = wall_pose_rows(&model, 5, 7);
        assert_eq!(rows.len(), 3 * 2);
        let motions = moving_walls(&model);
        for (r, row) in rows.chunks(2).enumerate() {
            let t = (5 + r) as f64 * 1e-4;
            for (k, pose) in row.iter().enumerate() {
                assert_eq!(*pose, WallPose::of(&motions[k].pose_in::<f32>(t)));
            }
        }
        assert_ne!(rows[0], rows[2], "the walls move between steps");
    }
}
