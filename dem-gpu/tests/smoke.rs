use dem_gpu::device::Gpu;

#[test]
fn a_kernel_runs_and_its_result_comes_back() {
    let Some(gpu) = Gpu::for_tests() else { return };
    eprintln!("adapter: {}", gpu.describe());
    let data: Vec<f32> = (0..1000).map(|i| i as f32).collect();
    let buf = gpu.storage("x", &data);
    let src = "@group(0) @binding(0) var<storage, read_write> x: array<f32>;
@compute @workgroup_size(64) fn main(@builtin(global_invocation_id) g: vec3<u32>, @builtin(num_workgroups) n: vec3<u32>) {
  let i = g.x + g.y * n.x * 64u;
  if (i < arrayLength(&x)) { x[i] = x[i] * 2.0; }
}";
    gpu.run_once(src, "main", &[&[&buf]], 1000);
    let out: Vec<f32> = gpu.read(&buf, 1000);
    assert!(out.iter().enumerate().all(|(i, v)| *v == 2.0 * i as f32));
}
