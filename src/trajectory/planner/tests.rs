//! The planner's settings, meshes and validation.

use super::*;

/// A mesh sized to a short problem keeps the points per second of the horizon it is laid
/// out for: 15 segments of 89 points over 1700 s are 5 segments of 30 over 500 s.
#[test]
fn a_mesh_sized_to_the_horizon_keeps_its_points_per_second() {
    let p = PlannerSettings {
        mesh_horizon_s: 1700.0,
        ..PlannerSettings::online()
    };
    let sized = |d: f64| {
        let (m12, m3) = p.meshes(d);
        (m12.segments(), m12.total_nodes(), m3.total_nodes())
    };
    assert_eq!(sized(1700.0), (15, 89, 45));
    assert_eq!(sized(3000.0), (15, 89, 45));
    assert_eq!(sized(500.0), (5, 30, 15));
    assert_eq!(sized(100.0), (MIN_SCALED_SEGMENTS, 24, 12));
    let unsized_mesh = PlannerSettings::online().meshes(500.0).0;
    assert_eq!(
        (unsized_mesh.segments(), unsized_mesh.total_nodes()),
        (15, 89)
    );
    assert!(
        PlannerSettings {
            mesh_horizon_s: -1.0,
            ..p
        }
        .validate()
        .is_err()
    );
}

/// The terminal window keeps 30 s segments over the last 150 s of a horizon-sized mesh,
/// whose other segments are 73 s long, a problem shorter than two windows is meshed at
/// the window's density throughout, and a long one keeps the full mesh.
#[test]
fn a_terminal_window_keeps_the_end_of_a_sized_mesh_fine() {
    let p = PlannerSettings {
        mesh_horizon_s: 1700.0,
        end_window_s: 150.0,
        end_window_segments: 5,
        ..PlannerSettings::online()
    };
    let duration_s = 440.0;
    let (m12, m3) = p.meshes(duration_s);
    // 290 s ahead of the window: 15 × 290 / 1700 rounds up to 3, raised to 4 segments.
    assert_eq!(m12.segments(), MIN_SCALED_SEGMENTS + 5);
    assert_eq!(m12.nodes[MIN_SCALED_SEGMENTS..], [6; 5]);
    assert_eq!(m3.nodes[MIN_SCALED_SEGMENTS..], [3; 5]);
    assert!(m12.validate().is_ok() && m3.validate().is_ok());
    let lengths: Vec<f64> = m12
        .breaks
        .windows(2)
        .map(|b| (b[1] - b[0]) * duration_s)
        .collect();
    for l in &lengths[..MIN_SCALED_SEGMENTS] {
        assert!((l - 290.0 / 4.0).abs() < 1e-9, "{lengths:?}");
    }
    for l in &lengths[MIN_SCALED_SEGMENTS..] {
        assert!((l - 30.0).abs() < 1e-9, "{lengths:?}");
    }
    // 200 s: 5 × 200 / 150 rounds up to 7 uniform segments of 28.6 s.
    assert_eq!(p.meshes(200.0).0.segments(), 7);
    // 1700 s: 14 segments ahead of the window would make 19: the full mesh instead.
    assert_eq!(p.meshes(1700.0).0.segments(), 15);
    assert_eq!(
        p.meshes(1700.0).0,
        PlannerSettings::online().meshes(1700.0).0
    );
    for bad in [
        PlannerSettings {
            end_window_s: -1.0,
            ..p
        },
        PlannerSettings {
            end_window_segments: 0,
            ..p
        },
    ] {
        assert!(bad.validate().is_err());
    }
}
