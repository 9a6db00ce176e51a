//! The twin test of shaders/position.wgsl against dem-core's `VoxelPos`:
//! relative vectors, the rounded position and the drift across voxels, bit
//! for bit. Every operation there is an addition or subtraction of inputs (no
//! product a compiler could fuse), so any device that follows IEEE rounding
//! gives the CPU's bits; a device that reassociates the relative vector's
//! sums (and so loses the voxels' accuracy) fails here.

use dem_core::position::{Position, VoxelPos};
use dem_core::rng::SplitMix64;
use dem_gpu::device::{compose, Gpu};
use nalgebra::Vector3;

const KERNEL: &str = r#"
@group(0) @binding(0) var<storage, read_write> inputs: array<vec4<f32>>;
@group(0) @binding(1) var<storage, read_write> outputs: array<vec4<f32>>;

// Case i: a = (inputs[5i], inputs[5i + 1]), b = (inputs[5i + 2], inputs[5i + 3]),
// the drift inputs[5i + 4].xyz in voxels of inputs[5i + 4].w.
@compute @workgroup_size(64)
fn twin(@builtin(global_invocation_id) gid: vec3<u32>) {
    let i = gid.x;
    if (5u * i >= arrayLength(&inputs)) {
        return;
    }
    let a = VoxelPos(inputs[5u * i].xyz, inputs[5u * i + 1u].xyz);
    let b = VoxelPos(inputs[5u * i + 2u].xyz, inputs[5u * i + 3u].xyz);
    let dx = inputs[5u * i + 4u];
    let moved = voxel_advance(a, dx.xyz, dx.w);
    outputs[4u * i] = vec4<f32>(voxel_relative(a, b), 0.0);
    outputs[4u * i + 1u] = vec4<f32>(voxel_approx(a), 0.0);
    outputs[4u * i + 2u] = vec4<f32>(moved.centre, 0.0);
    outputs[4u * i + 3u] = vec4<f32>(moved.offset, 0.0);
}
"#;

fn four(v: &Vector3<f32>, w: f32) -> [f32; 4] {
    [v.x, v.y, v.z, w]
}

#[test]
fn position_wgsl_is_the_twin_of_voxel_pos_bit_for_bit() {
    let Some(gpu) = Gpu::for_tests() else {
        return;
    };
    let mut rng = SplitMix64::new(11);
    let mut cases = Vec::new();
    for k in 0..4096 {
        // Voxels of 2^-6 m (8 mm beads) and 2^-3 m (a mill's balls).
        let voxel = if k % 4 == 3 { 0.125 } else { 1.0 / 64.0 };
        let x = [0, 1, 2].map(|_| rng.range(-0.6, 0.6));
        let d = 2.0 * voxel * rng.range(0.9, 1.0);
        let y = [0, 1, 2].map(|j| x[j] + rng.range(-1.0, 1.0) * d);
        let a = VoxelPos::from_f64(x, voxel);
        let b = VoxelPos::from_f64(y, voxel);
        let v = voxel as f32;
        // Drifts: within the voxel, across one, across many (a runaway), beyond
        // f32's range in voxels and not finite (left for the checks).
        let scale = match k % 16 {
            0 => 1e3 * v,
            1..=5 => 0.6 * v,
            _ => 1e-6 * v,
        };
        let mut dx = Vector3::from_fn(|_, _| rng.range(-1.0, 1.0) as f32 * scale);
        if k == 7 {
            dx.x = f32::NAN;
        }
        if k == 8 {
            dx.y = f32::INFINITY;
        }
        if k == 9 {
            // Finite, but beyond f32's range in voxels: left, not looped on.
            dx.z = 3e38;
        }
        cases.push((a, b, dx, v));
    }
    let inputs: Vec<[f32; 4]> = cases
        .iter()
        .flat_map(|(a, b, dx, v)| {
            [
                four(&a.centre, 0.0),
                four(&a.offset, 0.0),
                four(&b.centre, 0.0),
                four(&b.offset, 0.0),
                four(dx, *v),
            ]
        })
        .collect();
    let source = compose(&[include_str!("../src/shaders/position.wgsl"), KERNEL]);
    let (b_in, b_out) = (
        gpu.storage("inputs", &inputs),
        gpu.zeroed("outputs", (cases.len() * 4 * 16) as u64),
    );
    gpu.run_once(&source, "twin", &[&[&b_in, &b_out]], cases.len() as u32);
    let out: Vec<[f32; 4]> = gpu.read(&b_out, cases.len() * 4);
    let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    let (mut crossed, mut runaway) = (0, 0);
    for (i, (a, b, dx, v)) in cases.iter().enumerate() {
        let o = &out[4 * i..4 * i + 4];
        assert_eq!(
            bits(&o[0][..3]),
            bits(a.to(b).as_slice()),
            "relative, case {i}"
        );
        assert_eq!(
            bits(&o[1][..3]),
            bits(a.approx().as_slice()),
            "approx, case {i}"
        );
        let mut moved = *a;
        moved.advance(dx, *v);
        if dx.iter().all(|c| c.is_finite()) {
            assert_eq!(
                bits(&o[2][..3]),
                bits(moved.centre.as_slice()),
                "centre, case {i}"
            );
            assert_eq!(
                bits(&o[3][..3]),
                bits(moved.offset.as_slice()),
                "offset, case {i}"
            );
        } else {
            // NaN bits may differ; the finite axes must not.
            for k in 0..3 {
                if dx[k].is_finite() {
                    assert_eq!(o[2][k].to_bits(), moved.centre[k].to_bits(), "case {i}");
                    assert_eq!(o[3][k].to_bits(), moved.offset[k].to_bits(), "case {i}");
                }
            }
        }
        crossed += (moved.centre != a.centre) as usize;
        runaway += (dx.amax() > 2.0 * v) as usize;
    }
    // The cases met every branch.
    assert!(
        crossed > 500 && runaway > 200,
        "{crossed} crossed, {runaway} runaway"
    );
}
