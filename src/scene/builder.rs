//! Incremental construction of polygon soups (used by the OBJ loader and the generators).

use glam::Vec3;

/// Polygons in insertion order; the i-th polygon added gets id i + 1.
#[derive(Clone, Debug, Default)]
pub struct PolygonSoup {
    pub positions: Vec<Vec3>,
    pub offsets: Vec<u32>,
    pub vertices: Vec<u32>,
    pub material: Vec<u32>,
    pub object: Vec<u32>,
    pub objects: Vec<String>,
    pub materials: Vec<(String, Vec3)>,
}

impl PolygonSoup {
    pub fn new() -> Self {
        PolygonSoup { offsets: vec![0], ..Default::default() }
    }

    pub fn polygon_count(&self) -> usize {
        self.material.len()
    }

    /// Index of the material with this name, adding it if new.
    pub fn material(&mut self, name: &str, albedo: Vec3) -> u32 {
        if let Some(i) = self.materials.iter().position(|(n, _)| n == name) {
            return i as u32;
        }
        self.materials.push((name.to_string(), albedo));
        (self.materials.len() - 1) as u32
    }

    /// Index of the object with this name, adding it if new.
    pub fn object(&mut self, name: &str) -> u32 {
        if let Some(i) = self.objects.iter().rposition(|n| n == name) {
            return i as u32;
        }
        self.objects.push(name.to_string());
        (self.objects.len() - 1) as u32
    }

    /// Adds a polygon with its own vertices; returns its id (1-based).
    pub fn push_polygon(&mut self, pts: &[Vec3], material: u32, object: u32) -> u32 {
        let base = self.positions.len() as u32;
        self.positions.extend_from_slice(pts);
        self.vertices.extend(base..base + pts.len() as u32);
        self.offsets.push(self.vertices.len() as u32);
        self.material.push(material);
        self.object.push(object);
        self.material.len() as u32
    }

    /// Adds a polygon over existing vertex indices.
    pub fn push_indexed(&mut self, idx: &[u32], material: u32, object: u32) -> u32 {
        self.vertices.extend_from_slice(idx);
        self.offsets.push(self.vertices.len() as u32);
        self.material.push(material);
        self.object.push(object);
        self.material.len() as u32
    }

    /// A planar quad `o, o+u, o+u+v, o+v` (counter-clockwise seen from `u × v`).
    pub fn quad(&mut self, o: Vec3, u: Vec3, v: Vec3, material: u32, object: u32) -> u32 {
        self.push_polygon(&[o, o + u, o + u + v, o + v], material, object)
    }

    /// A rectangle split into `nu × nv` quads; returns the ids added.
    pub fn tiled_quad(&mut self, o: Vec3, u: Vec3, v: Vec3, nu: u32, nv: u32, material: u32, object: u32) -> Vec<u32> {
        let (du, dv) = (u / nu as f32, v / nv as f32);
        let mut ids = Vec::with_capacity((nu * nv) as usize);
        for j in 0..nv {
            for i in 0..nu {
                ids.push(self.quad(o + du * i as f32 + dv * j as f32, du, dv, material, object));
            }
        }
        ids
    }

    /// An axis-aligned box with outward-facing quads; `skip_bottom` omits the face on the floor.
    pub fn aabb_box(&mut self, min: Vec3, max: Vec3, material: u32, object: u32, skip_bottom: bool) -> u32 {
        let s = max - min;
        let (x, y, z) = (Vec3::X * s.x, Vec3::Y * s.y, Vec3::Z * s.z);
        let mut n = 0;
        // Each face: origin, u, v with u × v pointing outwards.
        self.quad(min, y, x, material, object); // -z
        self.quad(min + z, x, y, material, object); // +z
        self.quad(min, z, y, material, object); // -x
        self.quad(min + x, y, z, material, object); // +x
        self.quad(min + y, z, x, material, object); // +y
        n += 5;
        if !skip_bottom {
            self.quad(min, x, z, material, object); // -y
            n += 1;
        }
        n
    }
}
