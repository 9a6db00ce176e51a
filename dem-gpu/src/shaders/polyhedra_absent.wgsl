// Composed instead of polyhedron_contact.wgsl for scenes of spheres alone, so
// that their kernels carry none of the polyhedron code (the branches that
// would call it are never taken). `Manifold` itself is in common.wgsl.

fn manifold_geometry(m: Manifold) -> ContactGeometry {
    return no_contact();
}

fn manifold_merge(a: Manifold, b: Manifold) -> Manifold {
    return a;
}

fn polyhedron_polyhedron(sa: u32, pa: vec3<f32>, qa: vec4<f32>, sb: u32, pb: vec3<f32>, qb: vec4<f32>) -> Manifold {
    var m: Manifold;
    return m;
}

fn polyhedron_sphere(s: u32, p: vec3<f32>, q: vec4<f32>, centre: vec3<f32>, radius: f32) -> Manifold {
    var m: Manifold;
    return m;
}

fn polyhedron_plane(s: u32, p: vec3<f32>, q: vec4<f32>, point: vec3<f32>, normal: vec3<f32>) -> Manifold {
    var m: Manifold;
    return m;
}

fn polyhedron_polygon(s: u32, p: vec3<f32>, q: vec4<f32>, v: ptr<function, Polygon>, count: u32, normal: vec3<f32>) -> Manifold {
    var m: Manifold;
    return m;
}

fn shape_inertia_per_mass(s: u32) -> vec4<f32> {
    return vec4<f32>(0.0);
}
