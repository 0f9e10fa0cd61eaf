//! Packed copies of body state for the hot loops (detection, contact laws).
//! Rebuilt from the components at the start of `Detect` each step; the
//! components stay the source of truth.
use std::collections::HashMap;
use std::hash::{DefaultHasher, Hash, Hasher};
use std::sync::Arc;

use bevy_ecs::prelude::*;
use glam::DVec2;

use super::{MassProps, Pose, Velocity};
use crate::shape::Shape;

/// What the narrow phase and the contact laws read of one body, in one
/// 64-byte line: a contact's gather touches one line per body (and checks
/// one index), instead of one per quantity.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[repr(C, align(64))]
pub struct BodyState {
    pub pos: DVec2,
    pub vel: DVec2,
    pub spin: f64,
    pub mass: f64,
    /// The radius of a disk, 0 for other shapes (narrow-phase fast path).
    pub disk_radius: f64,
    pub angle: f64,
}

impl BodyState {
    /// Copy the body's motion (all but the disk radius) from its components.
    #[inline(always)]
    pub fn set_motion(&mut self, pose: &Pose, vel: &Velocity, mass: &MassProps) {
        self.pos = pose.pos;
        self.angle = pose.angle;
        self.vel = vel.lin;
        self.spin = vel.ang;
        self.mass = mass.mass;
    }
}

/// Particle state packed by [`crate::model::Particle::index`].
#[derive(Resource, Default, Debug)]
pub struct Bodies {
    /// Position, velocity, spin, mass, disk radius, angle.
    pub state: Vec<BodyState>,
    /// (cos, sin) of `angle` for polygons (packed each step, so that the
    /// narrow phase needs no trigonometry per pair); unused for disks.
    pub rot: Vec<DVec2>,
    pub material: Vec<u16>,
    /// Each body's shape, one shared copy per distinct shape
    /// ([`Bodies::set_shape`]): a bi-disperse hexagon sample reads two
    /// polygons in the narrow phase, which stay in L1, instead of one
    /// ≈ 450-byte copy per body.
    pub shape: Vec<Arc<Shape>>,
    /// The distinct shapes seen, by a hash of their defining numbers.
    distinct: HashMap<u64, Vec<Arc<Shape>>>,
    /// Bounding radius of each shape (broad phase).
    pub bound: Vec<f64>,
    /// Some body is not a disk (its `rot` is packed each step); set with
    /// the shapes.
    pub any_polygon: bool,
    /// Force and torque from contacts this step.
    pub force: Vec<DVec2>,
    pub torque: Vec<f64>,
    /// The particles are one table whose rows are the indices 0..n in
    /// order (checked by `pack_bodies` each step): per-particle passes may
    /// then split the table's rows and the packed arrays alike.
    pub rows_in_order: bool,
    /// Whether the passes over pairs hint the cache ahead and the fused
    /// pass works in blocks ([`Bodies::prefetching`]): `None` (the
    /// default) decides by the sample's size; tests force it to check that
    /// both ways give the same bits.
    pub cache_hints: Option<bool>,
    /// Every polygon pair by the scalar narrow phase, none in vector lanes
    /// (`schedule.contact_lanes = false`; the same numbers).
    pub scalar_narrow_phase: bool,
    /// Rows the lanes decided since the simulation started
    /// ([`Bodies::lane_rows`]); each range of the narrow phase adds its
    /// count once at its end (a handful of additions per step).
    lane_rows: std::sync::atomic::AtomicUsize,
}

impl Bodies {
    pub fn len(&self) -> usize {
        self.state.len()
    }
    pub fn is_empty(&self) -> bool {
        self.state.is_empty()
    }
    /// Whether the passes over pairs hint the cache ahead
    /// ([`crate::core::prefetch`]): when the packed states outgrow L2. Smaller
    /// samples stay in cache and would only pay for the hints.
    #[inline(always)]
    pub fn prefetching(&self) -> bool {
        self.cache_hints
            .unwrap_or(self.state.len() >= crate::core::prefetch::MIN_BODIES)
    }
    /// How many contact rows the vector lanes have decided
    /// (`crate::shape::noted4`) since the simulation started: whether a
    /// sample takes them.
    pub fn lane_rows(&self) -> usize {
        self.lane_rows.load(std::sync::atomic::Ordering::Relaxed)
    }
    /// Count `n` more rows decided by the lanes ([`Bodies::lane_rows`]).
    pub fn add_lane_rows(&self, n: usize) {
        if n > 0 {
            self.lane_rows
                .fetch_add(n, std::sync::atomic::Ordering::Relaxed);
        }
    }
    /// Hint the cache to fetch the state of a pair's second body, if it is
    /// a particle ([`crate::core::prefetch`]).
    #[inline(always)]
    pub fn prefetch_other(&self, other: super::Other) {
        if let super::Other::Particle(j) = other
            && let Some(s) = self.state.get(j as usize)
        {
            crate::core::prefetch::prefetch(s);
        }
    }
    /// Set body `i`'s shape to (the shared copy of) `s`, with its bounding
    /// radius and disk radius (0 for other shapes). Returns whether the
    /// bounding radius changed (bit for bit: the Verlet list then goes stale).
    pub fn set_shape(&mut self, i: usize, s: &Shape) -> bool {
        let bound = s.bounding_radius();
        let moved = bound.to_bits() != self.bound[i].to_bits();
        self.bound[i] = bound;
        self.state[i].disk_radius = match s {
            Shape::Disk { radius } => *radius,
            Shape::Polygon(_) => 0.0,
        };
        if *self.shape[i] != *s {
            self.shape[i] = self.shared(s);
        }
        moved
    }

    /// Forget the distinct shapes no body uses any more (shapes that change
    /// every step, as in a radius expansion, would otherwise pile up).
    pub fn prune_shapes(&mut self) {
        self.distinct.retain(|_, bucket| {
            bucket.retain(|x| Arc::strong_count(x) > 1);
            !bucket.is_empty()
        });
    }

    /// Number of distinct shapes kept.
    #[cfg(test)]
    fn distinct_shapes(&self) -> usize {
        self.distinct.values().map(Vec::len).sum()
    }

    /// The shared copy of `s`, made on first sight.
    fn shared(&mut self, s: &Shape) -> Arc<Shape> {
        let bucket = self.distinct.entry(shape_key(s)).or_default();
        if let Some(found) = bucket.iter().find(|x| ***x == *s) {
            return found.clone();
        }
        let new = Arc::new(s.clone());
        bucket.push(new.clone());
        new
    }

    /// Position of body `i`.
    #[inline]
    pub fn pos(&self, i: usize) -> DVec2 {
        self.state[i].pos
    }
    /// Grow every buffer to `n` bodies.
    pub fn resize(&mut self, n: usize) {
        self.state.resize(n, BodyState::default());
        self.rot.resize(n, DVec2::X);
        self.material.resize(n, 0);
        if self.shape.len() < n {
            let none = self.shared(&Shape::Disk { radius: 0.0 });
            self.shape.resize(n, none);
        }
        self.shape.truncate(n);
        self.bound.resize(n, 0.0);
        self.force.resize(n, DVec2::ZERO);
        self.torque.resize(n, 0.0);
    }
}

/// A hash of the numbers that define a shape (equal shapes, equal keys).
fn shape_key(s: &Shape) -> u64 {
    let mut h = DefaultHasher::new();
    match s {
        Shape::Disk { radius } => (0u8, radius.to_bits()).hash(&mut h),
        Shape::Polygon(p) => {
            (1u8, p.overlap as u8).hash(&mut h);
            for v in &p.vertices {
                (v.x.to_bits(), v.y.to_bits()).hash(&mut h);
            }
        }
    }
    h.finish()
}

/// Wall state packed by [`crate::model::Wall::index`].
#[derive(Resource, Default, Debug)]
pub struct WallBodies {
    pub center: Vec<DVec2>,
    pub normal: Vec<DVec2>,
    pub half_length: Vec<f64>,
    pub velocity: Vec<DVec2>,
    pub material: Vec<u16>,
    pub force: Vec<DVec2>,
    pub normal_force: Vec<f64>,
    pub tangential_force: Vec<f64>,
    pub stiffness: Vec<f64>,
    pub contacts: Vec<u32>,
}

impl WallBodies {
    pub fn len(&self) -> usize {
        self.center.len()
    }
    pub fn is_empty(&self) -> bool {
        self.center.is_empty()
    }
    pub fn tangent(&self, w: usize) -> DVec2 {
        let n = self.normal[w];
        DVec2::new(n.y, -n.x)
    }
    pub fn resize(&mut self, n: usize) {
        self.center.resize(n, DVec2::ZERO);
        self.normal.resize(n, DVec2::Y);
        self.half_length.resize(n, 0.0);
        self.velocity.resize(n, DVec2::ZERO);
        self.material.resize(n, 0);
        self.force.resize(n, DVec2::ZERO);
        self.normal_force.resize(n, 0.0);
        self.tangential_force.resize(n, 0.0);
        self.stiffness.resize(n, 0.0);
        self.contacts.resize(n, 0);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::shape::ConvexPolygon;

    #[test]
    fn equal_shapes_share_one_copy_and_unused_ones_are_dropped() {
        let hex = |r: f64| Shape::Polygon(Box::new(ConvexPolygon::regular(6, r).unwrap()));
        let mut b = Bodies::default();
        b.resize(6);
        for i in 0..6 {
            b.set_shape(i, &hex(if i % 2 == 0 { 1e-3 } else { 2e-3 }));
        }
        assert!(Arc::ptr_eq(&b.shape[0], &b.shape[4]));
        assert!(Arc::ptr_eq(&b.shape[1], &b.shape[5]));
        assert!(!Arc::ptr_eq(&b.shape[0], &b.shape[1]));
        assert_eq!(*b.shape[1], hex(2e-3));
        // A radius expansion: every step a new size for everyone.
        for step in 1..50 {
            for i in 0..6 {
                let r = if i % 2 == 0 { 1e-3 } else { 2e-3 };
                b.set_shape(i, &hex(r * (1.0 + 1e-3 * step as f64)));
            }
            b.prune_shapes();
        }
        // Two sizes in use, plus the zero disk `resize` filled with (held
        // by nobody now, so pruned).
        assert_eq!(b.distinct_shapes(), 2);
        assert!(Arc::ptr_eq(&b.shape[0], &b.shape[2]));
    }
}
