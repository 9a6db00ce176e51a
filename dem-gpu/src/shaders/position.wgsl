// Positions in voxels: the WGSL twin of dem-core/src/position.rs. A position
// is a voxel's centre, an f32 multiple of the power-of-two voxel size V
// (exact), and an offset in [-V/2, V/2): two centres subtract exactly, so the
// relative vector of two nearby particles is rounded at the spacing of its
// own length and of V, not of |x|. No operation relies on exact rounding
// tricks: each one's error is bounded by the spacing of its own small result,
// whatever a shader compiler fuses.

struct VoxelPos {
    centre: vec3<f32>,
    offset: vec3<f32>,
}

// b - a (the CPU's `Position::to`).
fn voxel_relative(a: VoxelPos, b: VoxelPos) -> vec3<f32> {
    return (b.centre - a.centre) + (b.offset - a.offset);
}

// The position rounded to f32 (the CPU's `approx`).
fn voxel_approx(p: VoxelPos) -> vec3<f32> {
    return p.centre + p.offset;
}

// Moves the position by dx (the CPU's `advance` and `recentre`): an offset
// leaving [-V/2, V/2) moves to its voxel by exact steps of V; a runaway jump
// of two voxels or more in one go; a non-finite one is left for the checks.
fn voxel_advance(p: VoxelPos, dx: vec3<f32>, voxel: f32) -> VoxelPos {
    var c = p.centre;
    var o = p.offset + dx;
    let half = 0.5 * voxel;
    for (var k = 0; k < 3; k++) {
        if (!(abs(o[k]) < 2.0 * voxel)) {
            // On the bits: a compiler may assume no NaN (checks.wgsl, finite).
            if ((bitcast<u32>(o[k]) & 0x7f800000u) == 0x7f800000u) {
                continue;
            }
            let n = round(o[k] / voxel) * voxel;
            // An offset beyond f32's range over V (a runaway of 1e38 V) has no
            // voxel: left as it is, as a non-finite one (no endless loop).
            if ((bitcast<u32>(n) & 0x7f800000u) == 0x7f800000u) {
                continue;
            }
            o[k] -= n;
            c[k] += n;
        }
        while (o[k] >= half) {
            o[k] -= voxel;
            c[k] += voxel;
        }
        while (o[k] < -half) {
            o[k] += voxel;
            c[k] -= voxel;
        }
    }
    return VoxelPos(c, o);
}
