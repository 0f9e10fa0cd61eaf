//! The separating-axis test's depths along face normals (a rotating-calipers
//! walk), and the face a clip starts with when no axis was chosen.
use glam::DVec2;

/// Penetration depth of `other` into `reference` along every outward face
/// normal of `reference`: `depth[i] = max_ref(n_i·x) − min_other(n_i·x)`.
/// Rotating-calipers walk, O(n + m). Returns false as soon as some depth is
/// negative (a separating axis).
pub(super) fn face_depths(
    reference: &[DVec2],
    normals: &[DVec2],
    other: &[DVec2],
    depth: &mut [f64],
) -> bool {
    let m = other.len();
    let n0 = normals[0];
    let mut j = 0;
    let mut fj = n0.dot(other[0]);
    for (k, w) in other.iter().enumerate().skip(1) {
        let f = n0.dot(*w);
        if f < fj {
            fj = f;
            j = k;
        }
    }
    for i in 0..reference.len() {
        let nrm = normals[i];
        fj = nrm.dot(other[j]);
        for _ in 0..m {
            let jn = if j + 1 == m { 0 } else { j + 1 };
            let f = nrm.dot(other[jn]);
            if f < fj {
                j = jn;
                fj = f;
            } else {
                break;
            }
        }
        let d = nrm.dot(reference[i]) - fj;
        if d < 0.0 {
            return false;
        }
        depth[i] = d;
    }
    true
}

/// The face whose outward normal looks most towards `dir` (the first one on
/// ties): when the bodies are apart, clipping by it usually empties the
/// other body at once.
#[inline(always)]
pub(super) fn facing_face(lines: &[(DVec2, f64)], dir: DVec2) -> usize {
    let (mut start, mut best) = (0, f64::NEG_INFINITY);
    for (i, (nrm, _)) in lines.iter().enumerate() {
        let x = nrm.dot(dir);
        if x > best {
            start = i;
            best = x;
        }
    }
    start
}
