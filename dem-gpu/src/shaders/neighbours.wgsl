// The neighbours stage (the broad phase): a hashed uniform grid rebuilt
// every step by a counting sort (count, exclusive prefix sum, scatter), so the
// work is linear in the particles and the grid needs no bounds. Cells are
// 2 r_max wide, so every contact partner is in the 27 cells around a
// particle. A particle is met only in its true cell (two cells may share a
// bucket), and each bucket's list is sorted by index so that runs are
// reproducible. The GPU's own way to dem-cpu's neighbours stage (which keeps
// Verlet lists instead): the same contacts are found. Reads particles, info;
// writes cell_of, cell_count, cell_start, cell_fill, sorted, block_sums (the
// forces stage reads cell_start and sorted).

fn cell_of_pos(p: vec3<f32>) -> vec3<i32> {
    // Clamped so that a particle far away (about to be stopped as non-finite
    // or leaving) still gets a cell.
    return vec3<i32>(clamp(floor((p - params.grid_origin) * params.inv_cell), vec3<f32>(-1.0e9), vec3<f32>(1.0e9)));
}

fn bucket(c: vec3<i32>) -> u32 {
    let u = bitcast<vec3<u32>>(c);
    return ((u.x * 73856093u) ^ (u.y * 19349663u) ^ (u.z * 83492791u)) & (params.cells - 1u);
}

@compute @workgroup_size(64)
fn neighbours_clear(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let k = thread_index(gid, nwg);
    if (k >= params.cells || halted()) {
        return;
    }
    atomicStore(&cell_count[k], 0u);
}

@compute @workgroup_size(64)
fn neighbours_count(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let i = thread_index(gid, nwg);
    if (i >= params.n || halted()) {
        return;
    }
    if (info[i].alive == 0u) {
        cell_of[i] = NONE;
        return;
    }
    let b = bucket(cell_of_pos(particle_position(particles[i])));
    cell_of[i] = b;
    atomicAdd(&cell_count[b], 1u);
}

const SCAN_BLOCK: u32 = 256u;
var<workgroup> scan_tmp: array<u32, 256>;

// Inclusive Hillis-Steele scan of scan_tmp by the 256 threads of a workgroup.
fn scan_workgroup(lid: u32) {
    for (var off = 1u; off < SCAN_BLOCK; off = off * 2u) {
        workgroupBarrier();
        var add = 0u;
        if (lid >= off) {
            add = scan_tmp[lid - off];
        }
        workgroupBarrier();
        scan_tmp[lid] = scan_tmp[lid] + add;
    }
    workgroupBarrier();
}

// Exclusive prefix sums of the counts within blocks of 256; block totals aside.
@compute @workgroup_size(256)
fn neighbours_scan_blocks(@builtin(local_invocation_id) lid3: vec3<u32>, @builtin(workgroup_id) wid: vec3<u32>) {
    let lid = lid3.x;
    let k = wid.x * SCAN_BLOCK + lid;
    let stop = halted();
    var v = 0u;
    if (k < params.cells && !stop) {
        v = atomicLoad(&cell_count[k]);
    }
    scan_tmp[lid] = v;
    scan_workgroup(lid);
    if (k < params.cells && !stop) {
        cell_start[k] = scan_tmp[lid] - v;
        if (lid == SCAN_BLOCK - 1u) {
            block_sums[wid.x] = scan_tmp[lid];
        }
    }
}

// Exclusive prefix sums of the block totals, by one workgroup; the grand total
// closes the last bucket.
@compute @workgroup_size(256)
fn neighbours_scan_sums(@builtin(local_invocation_id) lid3: vec3<u32>) {
    let lid = lid3.x;
    let blocks = params.cells / SCAN_BLOCK;
    let per = (blocks + SCAN_BLOCK - 1u) / SCAN_BLOCK;
    let first = lid * per;
    let stop = halted();
    var total = 0u;
    for (var k = first; k < min(first + per, blocks); k++) {
        total = total + block_sums[k];
    }
    scan_tmp[lid] = total;
    scan_workgroup(lid);
    if (stop) {
        return;
    }
    var run = scan_tmp[lid] - total;
    for (var k = first; k < min(first + per, blocks); k++) {
        let v = block_sums[k];
        block_sums[k] = run;
        run = run + v;
    }
    if (lid == SCAN_BLOCK - 1u) {
        cell_start[params.cells] = scan_tmp[lid];
    }
}

@compute @workgroup_size(256)
fn neighbours_scan_add(@builtin(local_invocation_id) lid3: vec3<u32>, @builtin(workgroup_id) wid: vec3<u32>) {
    let k = wid.x * SCAN_BLOCK + lid3.x;
    if (k >= params.cells || halted()) {
        return;
    }
    let s = cell_start[k] + block_sums[wid.x];
    cell_start[k] = s;
    atomicStore(&cell_fill[k], s);
}

@compute @workgroup_size(64)
fn neighbours_scatter(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let i = thread_index(gid, nwg);
    if (i >= params.n || halted() || cell_of[i] == NONE) {
        return;
    }
    sorted[atomicAdd(&cell_fill[cell_of[i]], 1u)] = i;
}

// Insertion sort of each bucket's few entries: the scatter's order is the
// device's, the sorted order is the same on every run.
@compute @workgroup_size(64)
fn neighbours_sort(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let b = thread_index(gid, nwg);
    if (b >= params.cells || halted()) {
        return;
    }
    let s = cell_start[b];
    let e = cell_start[b + 1u];
    for (var k = s + 1u; k < e; k++) {
        let v = sorted[k];
        var m = k;
        while (m > s && sorted[m - 1u] > v) {
            sorted[m] = sorted[m - 1u];
            m = m - 1u;
        }
        sorted[m] = v;
    }
}
