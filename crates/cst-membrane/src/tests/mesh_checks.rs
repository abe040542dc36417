//! Mesh validation and the cylinder generator.

use nalgebra::Vector3;

use crate::geometry::triangle_geometry;
use crate::{cylinder, CylinderSpec, Membrane, MembraneConfig, MembraneError, Mesh};

fn square() -> (Vec<Vector3<f64>>, Vec<[usize; 3]>) {
    (
        vec![
            Vector3::new(0.0, 0.0, 0.0),
            Vector3::new(1.0, 0.0, 0.0),
            Vector3::new(1.0, 1.0, 0.0),
            Vector3::new(0.0, 1.0, 0.0),
        ],
        vec![[0, 1, 2], [0, 2, 3]],
    )
}

#[test]
fn valid_square_is_accepted() {
    let (p, t) = square();
    assert!(Mesh::new(p, t).is_ok());
}

#[test]
fn inverted_triangle_is_named() {
    let (p, _) = square();
    let err = Mesh::new(p, vec![[0, 1, 2], [0, 3, 2]]).unwrap_err();
    assert_eq!(
        err,
        MembraneError::InvertedElement {
            element: 1,
            neighbour: 0,
            edge: [2, 0]
        }
    );
}

#[test]
fn degenerate_triangle_is_named() {
    let (mut p, t) = square();
    p.push(Vector3::new(2.0, 0.0, 0.0));
    p.push(Vector3::new(3.0, 0.0, 0.0));
    let mut t2 = t.clone();
    t2.push([1, 4, 5]); // collinear
    match Mesh::new(p, t2).unwrap_err() {
        MembraneError::DegenerateElement { element, .. } => assert_eq!(element, 2),
        e => panic!("wrong error {e:?}"),
    }
}

#[test]
fn unused_and_duplicate_nodes_are_named() {
    let (mut p, t) = square();
    p.push(Vector3::new(5.0, 5.0, 5.0));
    assert_eq!(
        Mesh::new(p, t.clone()).unwrap_err(),
        MembraneError::UnusedNode { node: 4 }
    );
    // Node 4 coincides with node 1 and is used by a second, separate triangle.
    let (mut p, mut t) = square();
    p.push(Vector3::new(1.0, 0.0, 0.0));
    p.push(Vector3::new(2.0, 0.0, 0.0));
    p.push(Vector3::new(2.0, 1.0, 0.0));
    t.push([4, 5, 6]);
    match Mesh::new(p, t).unwrap_err() {
        MembraneError::DuplicateNode {
            node, duplicate_of, ..
        } => assert_eq!((node, duplicate_of), (4, 1)),
        e => panic!("wrong error {e:?}"),
    }
}

#[test]
fn bad_indices_and_repeats_are_named() {
    let (p, _) = square();
    assert_eq!(
        Mesh::new(p.clone(), vec![[0, 1, 7]]).unwrap_err(),
        MembraneError::NodeIndexOutOfRange {
            element: 0,
            node: 7,
            n_nodes: 4
        }
    );
    assert_eq!(
        Mesh::new(p.clone(), vec![[0, 1, 2], [0, 3, 3]]).unwrap_err(),
        MembraneError::RepeatedNodeInElement {
            element: 1,
            node: 3
        }
    );
    assert_eq!(
        Mesh::new(p.clone(), vec![[0, 1, 2], [0, 2, 3], [1, 2, 0]]).unwrap_err(),
        MembraneError::DuplicateElement {
            element: 2,
            duplicate_of: 0
        }
    );
    let mut q = p.clone();
    q[2].y = f64::NAN;
    assert_eq!(
        Mesh::new(q, vec![[0, 1, 2], [0, 2, 3]]).unwrap_err(),
        MembraneError::NonFinite {
            what: "positions",
            node: 2
        }
    );
}

#[test]
fn non_manifold_edge_is_rejected() {
    let (mut p, mut t) = square();
    p.push(Vector3::new(0.5, 0.5, 1.0));
    t.push([2, 0, 4]); // third triangle on edge 0-2 ...
    match Mesh::new(p.clone(), t).unwrap_err() {
        // ... which is also traversed in the same direction as triangle 0's neighbour.
        MembraneError::NonManifoldEdge { edge, .. }
        | MembraneError::InvertedElement { edge, .. } => {
            assert!(edge.contains(&0) && edge.contains(&2))
        }
        e => panic!("wrong error {e:?}"),
    }
}

#[test]
fn invalid_config_and_generator_parameters_name_the_value() {
    let spec = CylinderSpec {
        radius: -1.0,
        height: 1.0,
        z0: 0.0,
        n_circ: 8,
        n_axial: 2,
    };
    match cylinder(&spec).unwrap_err() {
        MembraneError::InvalidParameter { name, value, .. } => {
            assert_eq!((name, value), ("radius", -1.0))
        }
        e => panic!("wrong error {e:?}"),
    }
    let mesh = cylinder(&CylinderSpec {
        radius: 1.0,
        ..spec
    })
    .unwrap()
    .mesh;
    let mut cfg = MembraneConfig::default();
    cfg.material.poisson_ratio = 0.5;
    match Membrane::new(mesh, cfg).unwrap_err() {
        MembraneError::InvalidParameter { name, .. } => assert_eq!(name, "poisson_ratio"),
        e => panic!("wrong error {e:?}"),
    }
}

#[test]
fn cylinder_has_outward_normals_rings_balanced_diagonals_and_uniform_valence() {
    let (r, h, z0, nc, na) = (0.1, 0.3, -0.05, 15, 6);
    let c = cylinder(&CylinderSpec {
        radius: r,
        height: h,
        z0,
        n_circ: nc,
        n_axial: na,
    })
    .unwrap();
    assert_eq!(c.mesh.n_nodes(), nc * (na + 1));
    assert_eq!(c.mesh.n_triangles(), 2 * nc * na);
    for g in triangle_geometry(c.mesh.positions(), c.mesh.triangles()) {
        let radial = Vector3::new(g.centroid.x, g.centroid.y, 0.0).normalize();
        assert!(g.normal.dot(&radial) > 0.95, "normal not outward: {g:?}");
    }
    for &i in &c.bottom_ring {
        assert_eq!(c.mesh.positions()[i].z, z0);
    }
    for &i in &c.top_ring {
        assert!((c.mesh.positions()[i].z - (z0 + h)).abs() < 1e-15);
    }
    // The rings are exactly the boundary loops, in loop order.
    let loops = c.mesh.boundary_loops();
    assert_eq!(loops.len(), 2);
    assert!(loops.contains(&c.bottom_ring));
    let top_min = *c.top_ring.iter().min().unwrap();
    let pos = c.top_ring.iter().position(|&i| i == top_min).unwrap();
    let mut top_rot = c.top_ring.clone();
    top_rot.rotate_left(pos);
    assert!(loops.contains(&top_rot));
    // No handedness: as many diagonals rising to +theta as to -theta.
    let id = |i: usize, j: usize| j * nc + (i % nc);
    let mut edges = std::collections::HashSet::new();
    for t in c.mesh.triangles() {
        for k in 0..3 {
            let (a, b) = (t[k], t[(k + 1) % 3]);
            edges.insert((a.min(b), a.max(b)));
        }
    }
    let (mut rising, mut falling) = (0, 0);
    for j in 0..na {
        for i in 0..nc {
            let d1 = (
                id(i, j).min(id(i + 1, j + 1)),
                id(i, j).max(id(i + 1, j + 1)),
            );
            let d2 = (
                id(i + 1, j).min(id(i, j + 1)),
                id(i + 1, j).max(id(i, j + 1)),
            );
            rising += edges.contains(&d1) as usize;
            falling += edges.contains(&d2) as usize;
        }
    }
    assert_eq!(rising + falling, nc * na);
    assert_eq!(rising, falling);
    // Every interior node has six triangles, every ring node three: the consistent
    // pressure loads are then uniform.
    let mut valence = vec![0usize; c.mesh.n_nodes()];
    for t in c.mesh.triangles() {
        for &i in t {
            valence[i] += 1;
        }
    }
    for (i, &v) in valence.iter().enumerate() {
        let ring = i < nc || i >= nc * na;
        assert_eq!(v, if ring { 3 } else { 6 }, "node {i}");
    }
}
