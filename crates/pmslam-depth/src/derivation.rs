//! The geometry of Direct Depth, the corrected Eq. (3), and the choices made here.
//! (Documentation only; nothing in this module is code.)
//!
//! # Setting (the paper's §3.1 and Figure 3)
//!
//! A pinhole camera at height H above a flat ground looks forward, its optical axis pitched down
//! by α, with no roll. The paper's ground axes (Figure 3) are y forward along the ground and x
//! to the side (to the right in the image); image coordinates (u, v) run over U x V pixels with
//! v growing downwards. The *vertical plane P through the optical axis* contains the axis and
//! the vertical through the camera centre C; because there is no roll it is the camera's own
//! y-z plane, and it cuts the image along the centre column u = U/2.
//!
//! Write the focal lengths in pixels as f_x = (U/2) / tan(HFOV/2), f_y = (V/2) / tan(VFOV/2)
//! (the fields of view span the image edge to edge) and a pixel's *normalised* coordinates as
//! x̄ = (u − U/2)/f_x, ȳ = (v − V/2)/f_y. Its ray in the camera frame (x right, y down, z along
//! the axis) is r = (x̄, ȳ, 1).
//!
//! # The four equations
//!
//! **Eq. (1)**, `tan β = (2v/V − 1) tan(VFOV/2)`, is ȳ: β is the angle between the optical axis
//! and the projection (0, ȳ, 1) of r onto P, positive below the axis. Exact.
//!
//! **Eq. (2)**, `y = H / tan(α + β)`: the projected ray descends at α + β below the horizontal,
//! and the ground point G projects onto P at G' = (forward y, down H) from C. Exact for
//! 0 < α + β < π; α + β ≤ 0 means the ray is at or above the horizon (see below).
//!
//! **Eq. (3)** defines γ' as the angle at C between r and the plane P. The component of r normal
//! to P is x̄ and its projection onto P has length √(1 + ȳ²), so
//!
//! ```text
//! tan γ' = x̄ / √(1 + ȳ²)                                   (normalised coordinates)
//!        = (u − U/2) / √(f² + (v − V/2)²)                   (pixels, when f_x = f_y = f)
//! ```
//!
//! The pixel form's denominator is the distance from C to the image point (U/2, v), where P cuts
//! the image row of the feature: the adjacent side of the right triangle whose opposite side is
//! u − U/2. The typeset Eq. (3), `(u − U/2) / √((U/2 · tan(HFOV/2))² + v²)`, is garbled twice:
//! `U/2 · tan(HFOV/2)` should be `(U/2) / tan(HFOV/2) = f` (68.6 px instead of 955.4 px for the
//! paper's camera), and `v` should be the offset from the centre, `v − V/2`. As printed, a
//! feature at the right edge of the centre row would get γ' = 44° instead of 15° (a lateral
//! offset 3.6 times too large), and at the top-right corner 75° instead of 14.5° (14 times). When HFOV/U ≠ VFOV/V the pixels are not square and f_x ≠ f_y; the
//! pixel form above would then mix the two scales, so the crate uses the normalised form, which
//! in pixels reads `(u − U/2) / √(f_x² + (f_x/f_y)² (v − V/2)²)`.
//!
//! **Eq. (4)**, `x = √(H² + y²) tan γ'`: the triangle C G' G has a right angle at G' (G G' is
//! normal to P), its side C G' has length √(H² + y²) and its angle at C is γ'. Exact.
//!
//! Substituting, with s = sin α + ȳ cos α = sin(α + β) √(1 + ȳ²):
//!
//! ```text
//! y = H (cos α − ȳ sin α) / s,        x = H x̄ / s,
//! ```
//!
//! which is exactly the intersection of the rotated ray with the plane z = −H. So the paper's
//! method, with Eq. (3) corrected, is exact on flat ground, not an approximation.
//!
//! # What the crate implements, and why
//!
//! - [`Camera::pixel_to_ground`](crate::Camera::pixel_to_ground) evaluates Eqs. (1), (2),
//!   corrected (3) and (4) literally (atan, tan, hypot), each line naming its equation, so that
//!   the code is recognisably the paper's method. The test `paper_camera_matches_ray_plane_
//!   intersection_at_every_pixel` compares it with an independent ray-plane intersection
//!   (a rotation matrix applied to the pinhole ray) at all 262,144 pixels of the paper's
//!   512x512 image: the largest difference is 2.8e-15 m against the issue's 1e-9 m, and 2.2e-15
//!   m on a 640x480 camera with f_x ≠ f_y and a mount offset.
//! - The Jacobian is the derivative of the closed form above (it needs no trigonometry):
//!   ∂y/∂v = −H / (s² f_y), ∂x/∂u = H / (s f_x), ∂x/∂v = −H x̄ cos α / (s² f_y), ∂y/∂u = 0.
//!   In rover axes (forward = y, left = −x) these are the entries of
//!   [`Camera::ground_jacobian`](crate::Camera::ground_jacobian). On the centre column ∂y/∂v
//!   equals H cos²β / (f sin²(α + β)): 29.06 mm/px at the paper's top row and 3.91 mm/px at its
//!   bottom row. (The issue's "about 31 mm" is H / (f sin² 15°) = 31.25 mm, which leaves out
//!   the pinhole's cos²β = 0.933; its "about 4 mm" matches.)
//! - Ground -> pixel is the ordinary pinhole projection of the point in the camera frame, the
//!   inverse of the above; its Jacobian is analytic too and is the inverse matrix of the ground
//!   Jacobian.
//!
//! # The pixel convention
//!
//! Pixels follow OpenCV: u = column, v = row from the top, (0, 0) the *centre* of the top-left
//! pixel, so the image spans [−0.5, U − 0.5] x [−0.5, V − 0.5]. In the paper's Eq. (1) β runs
//! from −VFOV/2 at v = 0 to +VFOV/2 at v = V and is zero at v = V/2: its u, v are measured from
//! the image's top-left *edge*. Hence `u_paper = u + 0.5`, `v_paper = v + 0.5`, and the
//! principal point is at OpenCV (U/2 − 0.5, V/2 − 0.5) = (255.5, 255.5) for 512x512. The issue's
//! table agrees: the top pixel row (v = 0, half a pixel inside the field of view) lies 7.4495 m
//! ahead, "about 7.45 m", whereas the top edge (v = −0.5) lies 2 / tan 15° = 7.4641 m ahead.
//!
//! # Frames
//!
//! Rover frame: x forward, y left, z up (REP-103), ground at z = 0, camera centre at
//! (mount_x_m, mount_y_m, H). The paper's forward y is the rover's x (plus mount_x_m), its
//! rightward x is the rover's −y (plus mount_y_m). The camera has no yaw or roll.
//!
//! # The horizon
//!
//! A pixel with α + β ≤ 0 (equivalently v ≤ [`Camera::horizon_v`](crate::Camera::horizon_v) =
//! c_y − f_y tan α) has a ray that never descends: `pixel_to_ground` returns
//! [`DepthError::AboveHorizon`](crate::DepthError::AboveHorizon), never NaN or infinity. A ray
//! that descends so slightly that the ground point overflows an `f64` is reported the same way.
