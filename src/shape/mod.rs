//! Particle shapes and their narrow phases.
//!
//! A shape knows its area, its polar inertia, its bounding radius for the
//! broad phase and how to find a contact with another shape or a wall. The
//! contact laws never see the shape: they get a [`ContactPoint`].

mod corner;
pub mod disk;
pub mod dual;
mod fixed;
mod lanes;
pub mod noted4;
mod num;
pub mod polygon;
pub mod winkler;

use glam::DVec2;
use serde::{Deserialize, Serialize};

pub use polygon::{ConvexPolygon, OverlapMeasure};

/// One contact between two bodies, as the narrow phase finds it.
///
/// `normal` is a unit vector pointing from body `a` to body `b`; the force
/// the law computes acts on `b` along `+normal` (repulsion) and on `a`
/// opposite. `overlap` is positive when the bodies interpenetrate.
/// `curvature_a`/`curvature_b` are the radii of curvature handed to the law
/// (`f64::INFINITY` for a flat wall).
///
/// `force_scale` multiplies everything the law returns (forces, moment and
/// stiffness) before it is applied. It is 1 except for contacts whose
/// overlap is a potential of the configuration
/// ([`OverlapMeasure::Conservative`] and [`OverlapMeasure::Winkler`]): there the elastic force must be
/// f(δ)·|∂δ/∂x| along `normal` to be the exact gradient of the energy, and
/// `force_scale` = |∂δ/∂x| (about ½ at a corner, 1 for a face). The laws
/// never see it.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ContactPoint {
    pub normal: DVec2,
    pub overlap: f64,
    pub point: DVec2,
    pub curvature_a: f64,
    pub curvature_b: f64,
    #[serde(default = "one")]
    pub force_scale: f64,
}

impl ContactPoint {
    /// A placeholder value (no contact): unit normal along x, no overlap.
    pub const NONE: ContactPoint = ContactPoint {
        normal: DVec2::X,
        overlap: 0.0,
        point: DVec2::ZERO,
        curvature_a: 1.0,
        curvature_b: 1.0,
        force_scale: 1.0,
    };
}

fn one() -> f64 {
    1.0
}

/// The shape of a particle, in its body frame (centroid at the origin).
///
/// A polygon is boxed: it keeps inline copies of a small polygon's vertices
/// and face lines for the narrow phase (≈ 400 bytes), which would otherwise
/// make every disk's `ShapeComp` that large too (≈ 0.4 kB more per disk).
/// `Bodies::shape` shares one copy per distinct shape.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum Shape {
    Disk { radius: f64 },
    Polygon(Box<ConvexPolygon>),
}

impl Shape {
    /// Cross-section area (m²).
    pub fn area(&self) -> f64 {
        match self {
            Shape::Disk { radius } => std::f64::consts::PI * radius * radius,
            Shape::Polygon(p) => p.area(),
        }
    }

    /// Polar second moment of area about the centroid divided by the area
    /// (m²); polar inertia = mass × this.
    pub fn inertia_per_mass(&self) -> f64 {
        match self {
            Shape::Disk { radius } => 0.5 * radius * radius,
            Shape::Polygon(p) => p.inertia_per_mass(),
        }
    }

    /// Radius of the smallest centred circle enclosing the shape.
    pub fn bounding_radius(&self) -> f64 {
        match self {
            Shape::Disk { radius } => *radius,
            Shape::Polygon(p) => p.bounding_radius(),
        }
    }

    /// Equivalent radius: that of the disk with the same area.
    pub fn equivalent_radius(&self) -> f64 {
        (self.area() / std::f64::consts::PI).sqrt()
    }

    /// Scale every length of the shape by `factor`.
    pub fn scaled(&self, factor: f64) -> Shape {
        match self {
            Shape::Disk { radius } => Shape::Disk {
                radius: radius * factor,
            },
            Shape::Polygon(p) => Shape::Polygon(Box::new(p.scaled(factor))),
        }
    }

    /// Registered name of the shape kind (as scenes spell it).
    pub fn kind_name(&self) -> &'static str {
        match self {
            Shape::Disk { .. } => "disk",
            Shape::Polygon(_) => "polygon",
        }
    }
}

/// Names of the shape kinds a scene may use.
pub const SHAPE_KINDS: &[&str] = &["disk", "polygon"];
