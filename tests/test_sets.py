"""Exact-answer tests of rvhmpc.sets: supports, vertices, set algebra and validation."""

from __future__ import annotations

from itertools import product

import numpy as np
import pytest

from rvhmpc.sets import Ellipsoid, Polytope

SQRT2 = np.sqrt(2.0)
ATOL = 1e-9


def rot2(theta: float) -> np.ndarray:
    c, s = np.cos(theta), np.sin(theta)
    return np.array([[c, -s], [s, c]])


def rot_x(theta: float) -> np.ndarray:
    c, s = np.cos(theta), np.sin(theta)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def same_points(V: np.ndarray, expected: np.ndarray, atol: float = 1e-9) -> bool:
    """Equal as sets of rows (order-free)."""
    V, expected = np.asarray(V, float), np.asarray(expected, float)
    if V.shape != expected.shape:
        return False
    return all(np.min(np.max(np.abs(V - e), axis=1)) <= atol for e in expected)


def signed_area(V: np.ndarray) -> float:
    x, y = V[:, 0], V[:, 1]
    return 0.5 * float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))


@pytest.fixture
def square() -> Polytope:
    return Polytope.box([-1.0, -1.0], [1.0, 1.0])


@pytest.fixture
def rotated_square(square: Polytope) -> Polytope:
    """[-1, 1]^2 rotated by 45 deg: vertices (+-sqrt2, 0), (0, +-sqrt2)."""
    return rot2(np.pi / 4) @ square


@pytest.fixture
def triangle() -> Polytope:
    return Polytope.from_vertices([[0.0, 0.0], [2.0, 0.0], [0.0, 1.0]])


@pytest.fixture
def W() -> Polytope:
    """Our vertical disturbance set: {0} x {0} x [-0.1, 0.1]."""
    return Polytope.box([0.0, 0.0, -0.1], [0.0, 0.0, 0.1])


@pytest.fixture
def cube() -> Polytope:
    return Polytope.box([-1.0, -1.0, -1.0], [1.0, 1.0, 1.0])


# ---------------------------------------------------------------- support
def test_box_support_closed_form() -> None:
    P = Polytope.box([-1.0, -3.0], [2.0, 4.0])
    assert P.is_box
    assert P.support([1.0, 1.0]) == pytest.approx(6.0)
    assert P.support([-1.0, 2.0]) == pytest.approx(9.0)
    h = P.support(np.array([[1.0, 0.0], [0.0, -1.0], [0.0, 0.0]]))
    assert h.shape == (3,)
    np.testing.assert_allclose(h, [2.0, 3.0, 0.0])


def test_unbounded_box_support() -> None:
    P = Polytope.box([-np.inf, 0.0], [1.0, np.inf])
    assert P.n_constraints == 2
    np.testing.assert_array_equal(
        P.support(np.array([[1.0, 0.0], [0.0, 1.0], [-1.0, 0.0], [0.0, -1.0]])), [1.0, np.inf, np.inf, 0.0]
    )
    assert not P.is_bounded()


def test_rotated_square_support(rotated_square: Polytope) -> None:
    assert not rotated_square.is_box
    assert rotated_square.support([1.0, 0.0]) == pytest.approx(SQRT2, abs=ATOL)
    assert rotated_square.support([0.0, -1.0]) == pytest.approx(SQRT2, abs=ATOL)
    assert rotated_square.support(np.array([1.0, 1.0]) / SQRT2) == pytest.approx(1.0, abs=ATOL)


def test_triangle_support(triangle: Polytope) -> None:
    D = np.array([[1.0, 1.0], [-1.0, -1.0], [1.0, 2.0], [0.0, 1.0], [-1.0, 3.0]])
    np.testing.assert_allclose(triangle.support(D), [2.0, 0.0, 2.0, 1.0, 3.0], atol=ATOL)


def test_degenerate_W_support(W: Polytope) -> None:
    D = np.array([[1.0, 1.0, 1.0], [0.0, 0.0, -2.0], [5.0, -3.0, 0.0], [0.0, 0.0, 0.0]])
    np.testing.assert_allclose(W.support(D), [0.1, 0.2, 0.0, 0.0], atol=ATOL)


def test_degenerate_non_box_support_by_lp(W: Polytope) -> None:
    Wr = rot_x(0.3) @ W  # a tilted segment: no longer a box, support goes through HiGHS
    assert not Wr.is_box
    ends = (rot_x(0.3) @ np.array([[0.0, 0.0, -0.1], [0.0, 0.0, 0.1]]).T).T
    rng = np.random.default_rng(0)
    D = rng.normal(size=(6, 3))
    np.testing.assert_allclose(Wr.support(D), np.max(D @ ends.T, axis=1), atol=1e-8)


def test_support_of_hull_matches_points() -> None:
    rng = np.random.default_rng(1)
    pts = rng.normal(size=(25, 3))
    P = Polytope.from_vertices(pts)
    D = rng.normal(size=(8, 3))
    np.testing.assert_allclose(P.support(D), np.max(D @ pts.T, axis=1), atol=1e-8)
    V = P.vertices()
    assert all(np.min(np.linalg.norm(pts - v, axis=1)) < 1e-8 for v in V)


# ---------------------------------------------------------------- vertices
def test_unit_square_vertices_ccw() -> None:
    V = Polytope.box([0.0, 0.0], [1.0, 1.0]).vertices()
    assert same_points(V, [[0, 0], [1, 0], [1, 1], [0, 1]])
    assert signed_area(V) == pytest.approx(1.0)
    assert not V.flags.writeable


def test_triangle_vertices(triangle: Polytope) -> None:
    V = triangle.vertices()
    assert same_points(V, [[0, 0], [2, 0], [0, 1]])
    assert signed_area(V) == pytest.approx(1.0)


def test_rotated_square_vertices_ccw(rotated_square: Polytope) -> None:
    V = rotated_square.vertices()
    assert same_points(V, [[SQRT2, 0], [0, SQRT2], [-SQRT2, 0], [0, -SQRT2]])
    assert signed_area(V) == pytest.approx(2.0 * 2.0)


def test_cube_has_8_vertices(cube: Polytope) -> None:
    V = cube.vertices()
    assert same_points(V, list(product([-1.0, 1.0], repeat=3)))
    Vr = (rot_x(0.4) @ cube).vertices()  # non-box path (half-space intersection)
    assert same_points(Vr, V @ rot_x(0.4).T)


def test_degenerate_vertices(W: Polytope) -> None:
    assert same_points(W.vertices(), [[0, 0, -0.1], [0, 0, 0.1]])
    Wr = rot_x(0.3) @ W  # degenerate, non-box: enumeration fallback
    assert same_points(Wr.vertices(), W.vertices() @ rot_x(0.3).T)
    flat = Polytope.from_vertices([[0, 0, 0], [1, 0, 1], [1, 1, 1], [0, 1, 0]])  # square in plane z = x
    assert same_points(flat.vertices(), [[0, 0, 0], [1, 0, 1], [1, 1, 1], [0, 1, 0]])
    assert flat.volume() == 0.0
    assert flat.contains([0.5, 0.5, 0.5]) and not flat.contains([0.5, 0.5, 0.6])


def test_vertices_of_unbounded_raises() -> None:
    with pytest.raises(ValueError, match="unbounded"):
        Polytope.box([0.0, -np.inf], [1.0, 1.0]).vertices()


# ---------------------------------------------------------------- set algebra
def test_box_minus_box_shrinks_bounds() -> None:
    X = Polytope.box([-5.0, -2.0, -1.0], [5.0, 2.0, 3.0])
    E = Polytope.box([-1.0, -0.5, -0.25], [1.0, 0.5, 0.25])
    Z = X - E
    assert Z.is_box
    lo, hi = Z.bounding_box()
    np.testing.assert_allclose(lo, [-4.0, -1.5, -0.75])
    np.testing.assert_allclose(hi, [4.0, 1.5, 2.75])


def test_box_minus_degenerate_W(W: Polytope) -> None:
    X = Polytope.box([-1.0, -1.0, -1.0], [1.0, 1.0, 1.0])
    lo, hi = (X - W).bounding_box()
    np.testing.assert_allclose(lo, [-1.0, -1.0, -0.9])
    np.testing.assert_allclose(hi, [1.0, 1.0, 0.9])


def test_box_plus_box() -> None:
    S = Polytope.box([-1.0, 0.0], [1.0, 2.0]) + Polytope.box([-0.5, -np.inf], [0.25, 1.0])
    assert S.is_box
    lo, hi = S.bounding_box()
    np.testing.assert_allclose(lo, [-1.5, -np.inf])
    np.testing.assert_allclose(hi, [1.25, 3.0])


def test_minkowski_sum_2d(square: Polytope) -> None:
    tri = Polytope.from_vertices([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]])
    S = tri + square
    assert same_points(S.vertices(), [[-1, -1], [2, -1], [2, 1], [1, 2], [-1, 2]])
    assert S.volume() == pytest.approx(8.5)


def test_minkowski_sum_2d_unbounded(triangle: Polytope) -> None:
    H = Polytope([[1.0, 1.0]], [0.0])  # half-plane x1 + x2 <= 0
    S = H + triangle  # = {x1 + x2 <= 2}
    assert S.support([1.0, 1.0]) == pytest.approx(2.0, abs=ATOL)
    assert S.support([1.0, 0.0]) == np.inf
    assert S.contains([3.0, -1.0]) and not S.contains([1.5, 1.0])


def test_minkowski_sum_3d_cube_plus_octahedron_is_exact(cube: Polytope) -> None:
    octa = Polytope.from_vertices(np.vstack([np.eye(3), -np.eye(3)]))
    S = cube + octa  # h_S(d) = ||d||_inf + ||d||_1; facets from edge pairs too
    rng = np.random.default_rng(2)
    D = np.vstack([rng.normal(size=(10, 3)), [[1.0, 1.0, 0.0], [1.0, 1.0, 1.0]]])
    expected = np.abs(D).max(axis=1) + np.abs(D).sum(axis=1)
    np.testing.assert_allclose(S.support(D), expected, atol=1e-8)


def test_minkowski_sum_with_degenerate_W(cube: Polytope, W: Polytope) -> None:
    E = rot_x(0.5) @ cube
    S = E + W
    rng = np.random.default_rng(3)
    D = rng.normal(size=(8, 3))
    np.testing.assert_allclose(S.support(D), E.support(D) + W.support(D), atol=1e-8)
    # prism: vol(E) + 0.2 * area of E's shadow on the x-y plane
    shadow = E.project([0, 1]).volume()
    assert S.volume() == pytest.approx(8.0 + 0.2 * shadow, rel=1e-9)


def test_translation(square: Polytope) -> None:
    x = np.array([2.0, -1.0])
    for P in (square + x, x + square):
        np.testing.assert_allclose(P.bounding_box()[0], [1.0, -2.0])
        np.testing.assert_allclose(P.bounding_box()[1], [3.0, 0.0])
    np.testing.assert_allclose((square - x).bounding_box()[1], [-1.0, 2.0])


def test_scaling(triangle: Polytope) -> None:
    assert same_points((2.0 * triangle).vertices(), [[0, 0], [4, 0], [0, 2]])
    assert same_points((triangle * -1.0).vertices(), [[0, 0], [-2, 0], [0, -1]])
    assert same_points((0 * triangle).vertices(), [[0, 0]])


def test_rotation_matches_from_vertices(square: Polytope, rotated_square: Polytope) -> None:
    R = rot2(np.pi / 4)
    Q = Polytope.from_vertices(square.vertices() @ R.T)
    assert rotated_square.contains(Q) and Q.contains(rotated_square)
    assert not rotated_square.contains(square)


def test_gain_times_box_is_exact_interval() -> None:
    E = Polytope.box([-1.0, 0.0, -4.0], [1.0, 2.0, 4.0])
    KE = np.array([[1.0, -2.0, 0.5]]) @ E
    assert KE.dim == 1
    lo, hi = KE.bounding_box()
    np.testing.assert_allclose([lo[0], hi[0]], [-7.0, 3.0], atol=ATOL)


def test_singular_and_rectangular_maps(square: Polytope, cube: Polytope) -> None:
    seg = np.array([[1.0, 1.0], [1.0, 1.0]]) @ square
    assert same_points(seg.vertices(), [[-2, -2], [2, 2]])
    assert seg.volume() == 0.0
    shadow = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]) @ (rot_x(0.0) @ cube)
    assert same_points(shadow.vertices(), [[-1, -1], [1, -1], [1, 1], [-1, 1]])


def test_projection_of_sheared_box() -> None:
    M = np.array([[1.0, 0.5, 0.0], [0.0, 1.0, 0.3], [0.2, 0.0, 1.0]])
    P = M @ Polytope.box([-1.0, -2.0, -3.0], [1.0, 2.0, 3.0])
    expected = [[-2, -3.2], [0, -3.2], [2, -2.8], [2, 3.2], [0, 3.2], [-2, 2.8]]
    V = P.project([0, 2]).vertices()
    assert same_points(V, expected, atol=1e-8)
    assert signed_area(V) > 0


def test_pontryagin_with_ellipsoid(square: Polytope) -> None:
    Z = square - Ellipsoid([[4.0, 0.0], [0.0, 1.0]])  # half-widths 0.5 and 1
    lo, hi = Z.bounding_box()
    np.testing.assert_allclose(lo, [-0.5, 0.0], atol=ATOL)
    np.testing.assert_allclose(hi, [0.5, 0.0], atol=ATOL)


def test_intersection(square: Polytope) -> None:
    P = square & Polytope([[1.0, 1.0]], [0.0])
    assert same_points(P.vertices(), [[-1, -1], [1, -1], [-1, 1]])
    assert P.volume() == pytest.approx(2.0)


# ---------------------------------------------------------------- containment and queries
def test_point_containment_with_tolerance(square: Polytope) -> None:
    assert square.contains([0.5, -0.5])
    assert square.contains([1.0, 1.0])
    assert [1.0 + 1e-10, 0.0] in square
    assert not square.contains([1.001, 0.0])
    assert square.contains([1.001, 0.0], tol=1e-2)
    np.testing.assert_array_equal(square.contains(np.array([[0.0, 0.0], [2.0, 0.0]])), [True, False])


def test_set_containment(square: Polytope, triangle: Polytope, W: Polytope) -> None:
    small = Polytope.box([-0.5, -0.5], [0.5, 0.5])
    assert square.contains(small) and not small.contains(square)
    tri = Polytope.from_vertices([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]])
    assert square.contains(tri) and not tri.contains(square)
    assert not square.contains(triangle)  # vertex (2, 0) sticks out
    assert Polytope.box([-1.0, -1.0, -0.1], [1.0, 1.0, 0.1]).contains(W)
    assert not Polytope.box([-1.0, -1.0, -0.05], [1.0, 1.0, 0.05]).contains(W)
    assert square.contains(Ellipsoid(np.eye(2))) and not square.contains(Ellipsoid(0.5 * np.eye(2)))
    assert square.equals(Polytope.from_vertices(square.vertices()))


def test_emptiness(W: Polytope) -> None:
    assert (Polytope.box([-np.inf], [0.0]) & Polytope.box([1.0], [np.inf])).is_empty()
    tilted = Polytope([[1.0, 1.0], [-1.0, -1.0]], [0.0, -1.0])  # x1 + x2 <= 0 and >= 1
    assert not tilted.is_box
    assert tilted.is_empty()
    assert tilted.support([1.0, 0.0]) == -np.inf
    assert tilted.vertices().shape == (0, 2)
    assert tilted.volume() == 0.0
    assert not W.is_empty()
    assert not (rot_x(0.3) @ W).is_empty()
    assert not Polytope([[1.0, 1.0]], [0.0]).is_empty()


def test_empty_pontryagin_difference(square: Polytope, rotated_square: Polytope) -> None:
    assert (square - Polytope.box([-2.0, -2.0], [2.0, 2.0])).is_empty()
    assert (rotated_square - Polytope.box([-1.2, -1.2], [1.2, 1.2])).is_empty()
    point = square - square
    assert not point.is_empty()
    assert same_points(point.vertices(), [[0.0, 0.0]])


def test_bounding_box_of_rotated_square(rotated_square: Polytope) -> None:
    lo, hi = rotated_square.bounding_box()
    np.testing.assert_allclose(lo, [-SQRT2, -SQRT2], atol=ATOL)
    np.testing.assert_allclose(hi, [SQRT2, SQRT2], atol=ATOL)
    assert rotated_square.is_bounded()


def test_volumes(cube: Polytope, triangle: Polytope, W: Polytope) -> None:
    assert Polytope.box([0.0, 0.0, 0.0], [2.0, 2.0, 2.0]).volume() == pytest.approx(8.0)
    assert (rot_x(0.7) @ cube).volume() == pytest.approx(8.0)
    assert triangle.volume() == pytest.approx(1.0)
    assert W.volume() == 0.0
    assert (rot_x(0.3) @ W).volume() == 0.0
    assert Polytope.box([0.0, -np.inf], [1.0, 0.0]).volume() == np.inf


def test_chebyshev_ball(triangle: Polytope) -> None:
    ball = Polytope.box([0.0, 0.0], [2.0, 4.0]).chebyshev_ball()
    assert ball.radius == pytest.approx(1.0)
    unit = Polytope.from_vertices([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]])
    r = (2.0 - SQRT2) / 2.0  # inradius of the right isosceles triangle with legs 1
    np.testing.assert_allclose(unit.chebyshev_center(), [r, r], atol=1e-8)
    with pytest.raises(ValueError, match="empty"):
        Polytope.empty(2).chebyshev_ball()


def test_minimal_drops_redundant_rows(square: Polytope) -> None:
    A = np.vstack([square.A, [[1.0, 1.0], [2.0, 0.0], [1.0, 1.0]]])
    b = np.concatenate([square.b, [5.0, 2.0, 2.0]])  # far, duplicate (scaled), touching at a vertex
    P = Polytope(A, b)
    assert not P.is_box
    M = P.minimal()
    assert M.n_constraints == 4
    assert M.equals(square)
    cut = Polytope(np.vstack([square.A, [[1.0, 1.0]]]), np.concatenate([square.b, [1.5]]))
    assert cut.minimal().n_constraints == 5


# ---------------------------------------------------------------- ellipsoid
def test_ellipsoid_support_closed_form() -> None:
    E = Ellipsoid([[4.0, 0.0], [0.0, 1.0]])
    D = np.array([[1.0, 0.0], [0.0, 1.0], [1.0, 1.0], [3.0, -2.0]])
    np.testing.assert_allclose(E.support(D), np.sqrt(D[:, 0] ** 2 / 4.0 + D[:, 1] ** 2))
    P = np.array([[2.0, 0.6], [0.6, 1.0]])
    F = Ellipsoid(P)
    d = np.array([0.3, -1.7])
    assert F.support(d) == pytest.approx(float(np.sqrt(d @ np.linalg.solve(P, d))))
    B = F.boundary(400)
    assert B.shape == (400, 2)
    np.testing.assert_allclose(np.einsum("ki,ij,kj->k", B, P, B), 1.0)
    assert signed_area(B[:-1]) > 0
    assert F.support(d) == pytest.approx(np.max(B @ d), rel=1e-3)
    assert F.contains([0.0, 0.0]) and not F.contains([0.0, 1.01])


def test_ellipsoid_bad_inputs() -> None:
    with pytest.raises(ValueError, match="symmetric"):
        Ellipsoid([[1.0, 0.5], [0.0, 1.0]])
    with pytest.raises(ValueError, match="positive definite"):
        Ellipsoid([[1.0, 0.0], [0.0, -1.0]])
    with pytest.raises(ValueError, match="P must be finite"):
        Ellipsoid([[1.0, np.nan], [np.nan, 1.0]])


# ---------------------------------------------------------------- validation and immutability
def test_bad_inputs_name_the_field() -> None:
    with pytest.raises(ValueError, match=r"A must be finite.*NaN"):
        Polytope([[1.0, np.nan]], [1.0])
    with pytest.raises(ValueError, match=r"b must be finite.*b\[1\] is NaN"):
        Polytope(np.eye(2), [1.0, np.nan])
    with pytest.raises(ValueError, match=r"b must have shape \(m,\) = \(2,\)"):
        Polytope(np.eye(2), [1.0, 1.0, 1.0])
    with pytest.raises(ValueError, match="A must be a 2-D"):
        Polytope([1.0, 2.0], [1.0, 2.0])
    with pytest.raises(ValueError, match=r"lo\[1\] = 2.0 > hi\[1\] = 1.0"):
        Polytope.box([0.0, 2.0], [1.0, 1.0])
    with pytest.raises(ValueError, match=r"lo must not be NaN"):
        Polytope.box([np.nan], [1.0])
    with pytest.raises(ValueError, match="hi must have the shape"):
        Polytope.box([0.0, 0.0], [1.0])
    with pytest.raises(ValueError, match="V must be finite"):
        Polytope.from_vertices([[0.0, 0.0], [np.inf, 1.0]])
    with pytest.raises(ValueError, match="d must have shape"):
        Polytope.box([0.0], [1.0]).support([1.0, 2.0])
    with pytest.raises(ValueError, match="dimensions differ"):
        Polytope.box([0.0], [1.0]) + Polytope.box([0.0, 0.0], [1.0, 1.0])


def test_immutable() -> None:
    A = np.eye(2)
    b = np.ones(2)
    P = Polytope(A, b)
    A[0, 0] = 5.0
    b[:] = -1.0
    np.testing.assert_array_equal(P.A, np.eye(2))
    np.testing.assert_array_equal(P.b, [1.0, 1.0])
    with pytest.raises(ValueError):
        P.A[0, 0] = 2.0
    assert "Polytope" in repr(P) and "Polytope.box" in repr(Polytope.box([0.0], [1.0]))


# ---------------------------------------------------------------- more exact answers (public API)
def hexagon(r: float = 1.0) -> np.ndarray:
    """Vertices of the regular hexagon of circumradius r, counter-clockwise from (r, 0)."""
    t = np.arange(6) * np.pi / 3.0
    return r * np.column_stack([np.cos(t), np.sin(t)])


@pytest.fixture
def octahedron() -> Polytope:
    """{x : |x1| + |x2| + |x3| <= 1} from its 8 rows (not a box)."""
    return Polytope(np.array(list(product([-1.0, 1.0], repeat=3))), np.ones(8))


def test_regular_hexagon_exact_answers() -> None:
    H = Polytope.from_vertices(hexagon(2.0))
    assert H.n_constraints == 6 and not H.is_box
    V = H.vertices()
    assert same_points(V, hexagon(2.0))
    area = 1.5 * np.sqrt(3.0) * 2.0**2  # 3 sqrt3 / 2 r^2
    assert signed_area(V) == pytest.approx(area)
    assert H.volume() == pytest.approx(area)
    # support: a vertex direction gives r, a facet normal gives the apothem r sqrt3 / 2
    assert H.support([1.0, 0.0]) == pytest.approx(2.0, abs=ATOL)
    assert H.support([0.0, 1.0]) == pytest.approx(np.sqrt(3.0), abs=ATOL)
    ball = H.chebyshev_ball()
    assert ball.radius == pytest.approx(np.sqrt(3.0), abs=1e-8)
    np.testing.assert_allclose(ball.center, [0.0, 0.0], atol=1e-8)


def test_octahedron_vertices_support_volume(octahedron: Polytope) -> None:
    assert not octahedron.is_box
    assert same_points(octahedron.vertices(), np.vstack([np.eye(3), -np.eye(3)]))
    assert octahedron.volume() == pytest.approx(4.0 / 3.0)
    D = np.random.default_rng(4).normal(size=(7, 3))
    np.testing.assert_allclose(octahedron.support(D), np.abs(D).max(axis=1), atol=1e-9)
    assert octahedron.chebyshev_ball().radius == pytest.approx(1.0 / np.sqrt(3.0), abs=1e-9)


def test_unit_simplex_volume_and_inradius() -> None:
    S = Polytope(np.vstack([-np.eye(3), np.ones((1, 3))]), [0.0, 0.0, 0.0, 1.0])
    assert same_points(S.vertices(), np.vstack([np.zeros(3), np.eye(3)]))
    assert S.volume() == pytest.approx(1.0 / 6.0)
    r = 1.0 / (3.0 + np.sqrt(3.0))  # distance r to each coordinate plane and (1 - 3 r) / sqrt3 to the slope
    ball = S.chebyshev_ball()
    assert ball.radius == pytest.approx(r, abs=1e-9)
    np.testing.assert_allclose(ball.center, [r, r, r], atol=1e-8)


def test_flat_non_box_triangle_by_enumeration() -> None:
    # {z = 0, x >= 0, y >= 0, x + y <= 1}: lower-dimensional and not a box
    F = Polytope([[0, 0, 1], [0, 0, -1], [-1, 0, 0], [0, -1, 0], [1, 1, 0]], [0, 0, 0, 0, 1])
    assert not F.is_box
    assert same_points(F.vertices(), [[0, 0, 0], [1, 0, 0], [0, 1, 0]])
    assert F.volume() == 0.0
    assert F.chebyshev_ball().radius == pytest.approx(0.0, abs=1e-9)
    assert F.support([1.0, 2.0, 3.0]) == pytest.approx(2.0, abs=ATOL)


def test_negation_and_vector_minus_polytope(triangle: Polytope) -> None:
    assert same_points((-triangle).vertices(), [[0, 0], [-2, 0], [0, -1]])
    P = np.array([1.0, 1.0]) - triangle  # {x - p : p in triangle}
    assert same_points(P.vertices(), [[1, 1], [-1, 1], [1, 0]])
    with pytest.raises(ValueError, match=r"x must have shape \(2,\)"):
        triangle + np.ones(3)
    with pytest.raises(ValueError, match="x must be finite"):
        triangle + np.array([np.nan, 0.0])


def test_chebyshev_ball_of_unbounded_sets_raises() -> None:
    with pytest.raises(ValueError, match="whole space"):
        Polytope(np.zeros((0, 2)), np.zeros(0)).chebyshev_ball()
    with pytest.raises(ValueError, match="every radius"):
        Polytope([[1.0, 1.0]], [0.0]).chebyshev_ball()
    assert Polytope.box([0.0, 0.0], [2.0, 0.0]).chebyshev_ball().radius == pytest.approx(0.0, abs=1e-12)


def test_minkowski_sum_edge_cases(cube: Polytope, octahedron: Polytope) -> None:
    half = Polytope([[1.0, 1.0, 1.0]], [0.0])
    with pytest.raises(NotImplementedError, match="both operands bounded"):
        half + octahedron
    slab = Polytope.box([-np.inf, -1.0, 0.0], [np.inf, 1.0, 1.0]) + cube  # boxes: closed form, 3-D too
    np.testing.assert_allclose(slab.bounding_box()[0], [-np.inf, -2.0, -1.0])
    np.testing.assert_allclose(slab.bounding_box()[1], [np.inf, 2.0, 2.0])
    assert (cube + Polytope.empty(3)).is_empty()
    with pytest.raises(TypeError):
        cube + Ellipsoid(np.eye(3))


def test_pontryagin_difference_edge_cases(square: Polytope, rotated_square: Polytope) -> None:
    assert (square - Polytope([[1.0, 0.0]], [0.0])).is_empty()  # Q unbounded along +x: nothing fits
    whole = square - Polytope.empty(2)  # P - {} is every x
    assert whole.n_constraints == 0 and not whole.is_bounded()
    R = Polytope(np.zeros((0, 2)), np.zeros(0)) - square
    assert R.n_constraints == 0
    # a rotated square minus a disc of radius 1/2: every facet moves in by 1/2, the apothem 1 becomes 1/2
    Z = rotated_square - Ellipsoid(4.0 * np.eye(2))
    assert Z.support(np.array([1.0, 1.0]) / SQRT2) == pytest.approx(0.5, abs=ATOL)
    assert Z.volume() == pytest.approx(1.0)


def test_linear_image_edge_cases(square: Polytope, triangle: Polytope) -> None:
    whole = Polytope(np.zeros((0, 2)), np.zeros(0))
    assert (rot2(0.3) @ whole).n_constraints == 0
    half = Polytope([[1.0, 1.0]], [0.0])  # x1 + x2 <= 0 maps under [1, 1] to (-inf, 0]
    lo, hi = (np.array([[1.0, 1.0]]) @ half).bounding_box()
    assert lo[0] == -np.inf and hi[0] == pytest.approx(0.0, abs=ATOL)
    with pytest.raises(ValueError, match="needs a bounded polytope"):
        np.ones((2, 2)) @ half
    assert (np.ones((3, 2)) @ Polytope.empty(2)).is_empty()
    lifted = np.array([[1.0, 0.0], [0.0, 1.0], [1.0, 1.0]]) @ triangle  # a flat triangle in R^3
    assert same_points(lifted.vertices(), [[0, 0, 0], [2, 0, 2], [0, 1, 1]])
    with pytest.raises(ValueError, match=r"M must have shape \(p, 2\)"):
        np.ones((2, 3)) @ square
    with pytest.raises(ValueError, match="M must be finite"):
        np.array([[np.inf, 0.0], [0.0, 1.0]]) @ square


def test_scaling_and_intersection_edge_cases(square: Polytope) -> None:
    with pytest.raises(ValueError, match="alpha must be finite"):
        np.inf * square
    with pytest.raises(TypeError):
        True * square
    with pytest.raises(TypeError):
        square & np.ones(2)
    with pytest.raises(ValueError, match="intersection: dimensions differ"):
        square & Polytope.box([0.0], [1.0])
    assert (0.0 * Polytope.empty(2)).is_empty()
    assert (square * 0.5).equals(Polytope.box([-0.5, -0.5], [0.5, 0.5]))


def test_projection_edge_cases(W: Polytope, octahedron: Polytope) -> None:
    with pytest.raises(ValueError, match=r"dims must be distinct indices in \[0, 3\)"):
        W.project([0, 0])
    with pytest.raises(ValueError, match="dims must be distinct"):
        W.project([3])
    with pytest.raises(ValueError, match="needs a bounded polytope"):
        Polytope([[1.0, 1.0, 1.0]], [0.0]).project([0, 1])
    strip = Polytope.box([-np.inf, 0.0, 1.0], [0.0, np.inf, 2.0]).project([2, 0])
    np.testing.assert_allclose(strip.bounding_box()[0], [1.0, -np.inf])
    np.testing.assert_allclose(strip.bounding_box()[1], [2.0, 0.0])
    assert (Polytope([[1.0, 1.0, 0.0], [-1.0, -1.0, 0.0]], [0.0, -1.0])).project([0]).is_empty()
    diamond = octahedron.project([0, 2])
    assert same_points(diamond.vertices(), [[1, 0], [0, 1], [-1, 0], [0, -1]])


def test_queries_of_empty_and_whole_sets() -> None:
    E = Polytope([[1.0, 1.0], [-1.0, -1.0]], [0.0, -1.0])
    assert E.is_bounded()
    lo, hi = E.bounding_box()
    np.testing.assert_array_equal(lo, [np.inf, np.inf])
    np.testing.assert_array_equal(hi, [-np.inf, -np.inf])
    assert E.minimal().is_empty() and E.minimal().n_constraints == 1
    assert "empty" in repr(E)
    R = Polytope(np.zeros((0, 2)), np.zeros(0))
    assert R.contains(Polytope.box([0.0, 0.0], [1.0, 1.0])) and R.contains(np.array([1e9, -1e9]))
    assert Polytope.box([0.0, 0.0], [1.0, 1.0]).contains(E)  # the empty set is in everything
    assert Polytope.empty(3).volume() == 0.0 and Polytope.empty(3).vertices().shape == (0, 3)
    with pytest.raises(ValueError, match="dim must be >= 1"):
        Polytope.empty(0)
    with pytest.raises(ValueError, match="other has dimension 3, expected 2"):
        R.contains(Polytope.empty(3))
    with pytest.raises(ValueError, match="single point"):
        np.zeros((2, 2)) in R  # noqa: B015  (the `in` operator itself must raise)


def test_box_detection_tolerates_rounding() -> None:
    P = Polytope([[1.0], [-1.0]], [1.0, -1.0 - 1e-12])  # 1 + 1e-12 <= x <= 1: one point, not empty
    assert P.is_box and not P.is_empty()
    np.testing.assert_allclose(P.bounding_box()[0], P.bounding_box()[1])
    assert Polytope([[1.0], [-1.0]], [1.0, -1.1]).is_empty()
    assert Polytope([[0.0, 0.0]], [-1.0]).is_empty()
    assert Polytope([[0.0, 0.0]], [1.0]).support([1.0, 0.0]) == np.inf
    M = Polytope.box([0.0, -np.inf], [1.0, 2.0]).minimal()
    assert M.is_box and M.n_constraints == 3


def test_from_vertices_low_dimensional_hulls() -> None:
    seg = Polytope.from_vertices([[3.0], [-1.0], [0.5]])
    assert seg.is_box and seg.bounding_box()[0][0] == -1.0 and seg.bounding_box()[1][0] == 3.0
    pt = Polytope.from_vertices([[1.0, 2.0], [1.0, 2.0]])
    assert same_points(pt.vertices(), [[1.0, 2.0]])
    line = Polytope.from_vertices([[0.0, 0.0, 0.0], [1.0, 2.0, 3.0], [0.5, 1.0, 1.5]])
    assert same_points(line.vertices(), [[0, 0, 0], [1, 2, 3]])
    assert line.support([1.0, 1.0, 1.0]) == pytest.approx(6.0, abs=1e-9)
    with pytest.raises(ValueError, match=r"V must be a 2-D array"):
        Polytope.from_vertices(np.zeros((0, 2)))


def test_vertices_are_cached_and_read_only(rotated_square: Polytope) -> None:
    V = rotated_square.vertices()
    assert V is rotated_square.vertices()
    assert not V.flags.writeable
    lo, hi = rotated_square.bounding_box()
    assert not lo.flags.writeable and not hi.flags.writeable


# ---------------------------------------------------------------- the units behind Polytope
def test_lp_maximize_outcomes() -> None:
    from rvhmpc.sets.lp import LPStatus, maximize

    A = np.array([[1.0, 0.0], [0.0, 1.0], [-1.0, 0.0], [0.0, -1.0], [1.0, 1.0]])
    sol = maximize(np.array([1.0, 1.0]), A, np.array([1.0, 1.0, 0.0, 0.0, 1.5]))
    assert sol.status is LPStatus.OPTIMAL and sol.value == pytest.approx(1.5)
    assert sol.x is not None and sol.x.sum() == pytest.approx(1.5)
    bad = maximize(np.array([1.0]), np.array([[1.0], [-1.0]]), np.array([0.0, -1.0]))
    assert (bad.status, bad.value, bad.x) == (LPStatus.INFEASIBLE, -np.inf, None)
    up = maximize(np.array([1.0]), np.array([[-1.0]]), np.array([0.0]))
    assert (up.status, up.value, up.x) == (LPStatus.UNBOUNDED, np.inf, None)
    free = maximize(np.zeros(2), np.zeros((0, 2)), np.zeros(0))
    assert free.status is LPStatus.OPTIMAL and free.value == 0.0
    assert maximize(np.ones(2), np.zeros((0, 2)), np.zeros(0)).status is LPStatus.UNBOUNDED
    with pytest.raises(AttributeError):
        sol.value = 0.0  # type: ignore[misc]  (a frozen result)


def test_row_operations_exact() -> None:
    from rvhmpc.sets.hrep import HRep, has_infeasible_zero_row, merge_rows, normalize_rows, snap_rows

    A = np.array([[3.0, 4.0], [0.0, 0.0], [0.0, -2.0]])
    H = normalize_rows(A, np.array([10.0, 1.0, 4.0]))
    np.testing.assert_allclose(H.A, [[0.6, 0.8], [0.0, -1.0]])
    np.testing.assert_allclose(H.b, [2.0, 2.0])
    assert not has_infeasible_zero_row(A, np.array([10.0, 1.0, 4.0]))
    assert has_infeasible_zero_row(A, np.array([10.0, -1.0, 4.0]))
    S = snap_rows(np.array([[2.0, 1e-14]]), np.array([4.0]))
    np.testing.assert_array_equal(S.A, [[1.0, 0.0]])
    np.testing.assert_array_equal(S.b, [2.0])
    An = np.array([[1.0, 0.0], [1.0, 1e-12], [0.0, 1.0]])
    bn = np.array([1.0, 0.5, 2.0])
    np.testing.assert_array_equal(merge_rows(An, bn, keep="min"), [1, 2])
    np.testing.assert_array_equal(merge_rows(An, bn, keep="max"), [0, 2])
    assert HRep.empty(3).A.shape == (1, 3) and HRep.empty(3).b[0] == -1.0
    assert HRep.whole(2).A.shape == (0, 2) and HRep.whole(2).dim == 2


def test_irredundant_rows_exact(square: Polytope) -> None:
    from rvhmpc.sets.hrep import irredundant_rows, normalize_rows

    # square rows, then a far row, a scaled duplicate, a row touching at a vertex, a cutting row and a
    # row that cuts a corner off by only 0.045
    A = np.vstack([square.A, [[1.0, 1.0], [2.0, 0.0], [1.0, 1.0], [1.0, -1.0], [1.0, 0.5]]])
    b = np.concatenate([square.b, [5.0, 2.0, 2.0, 1.0, 1.45]])
    H = normalize_rows(A, b)
    np.testing.assert_array_equal(irredundant_rows(H.A, H.b), [0, 1, 2, 3, 7, 8])


def test_box_closed_forms() -> None:
    from rvhmpc.sets.box import box_hrep, box_support, box_vertices, box_volume, detect_box

    assert detect_box(np.array([[1.0, 1.0]]), np.array([1.0])) is None
    box = detect_box(np.array([[2.0, 0.0], [0.0, -3.0], [4.0, 0.0]]), np.array([4.0, 6.0, 12.0]))
    assert box is not None and not box.empty
    np.testing.assert_array_equal(box.lo, [-np.inf, -2.0])
    np.testing.assert_array_equal(box.hi, [2.0, np.inf])
    assert not box.lo.flags.writeable
    D = np.array([[1.0, 0.0], [-1.0, 0.0], [0.0, -1.0], [0.0, 1.0]])
    np.testing.assert_array_equal(box_support(box, D), [2.0, np.inf, 2.0, np.inf])
    empty = detect_box(np.array([[0.0, 0.0]]), np.array([-1.0]))
    assert empty is not None and empty.empty and box_volume(empty) == 0.0
    flat = detect_box(*_rows(box_hrep(np.array([0.0, 1.0]), np.array([1.0, 1.0]))))
    assert flat is not None
    np.testing.assert_array_equal(box_vertices(flat), [[0.0, 1.0], [1.0, 1.0]])
    assert box_volume(flat) == 0.0
    H = box_hrep(np.array([-np.inf, -1.0]), np.array([3.0, np.inf]))
    np.testing.assert_array_equal(H.A, [[1.0, 0.0], [0.0, -1.0]])
    np.testing.assert_array_equal(H.b, [3.0, 1.0])
    # a flat, unbounded box has measure 0 (not 0 * inf = NaN)
    assert Polytope.box([0.0, -np.inf], [0.0, np.inf]).volume() == 0.0


def _rows(H) -> tuple[np.ndarray, np.ndarray]:
    return H.A, H.b


def test_hull_units_exact() -> None:
    from rvhmpc.sets.hull import affine_rank, hull_facets, hull_hrep, hull_volume

    tetra = np.vstack([np.zeros(3), np.eye(3)])
    assert [affine_rank(tetra[:k]) for k in (1, 2, 3, 4)] == [0, 1, 2, 3]
    assert affine_rank(np.array([[1.0, 1.0], [2.0, 2.0], [3.0, 3.0]])) == 1
    assert hull_volume(tetra) == pytest.approx(1.0 / 6.0)
    assert hull_volume(tetra[:3]) == 0.0
    grid = np.array(list(product([-1.0, 0.0, 1.0], repeat=2)))  # square with edge midpoints and center
    H = hull_hrep(np.vstack([grid, grid]))
    rows = sorted(zip(map(tuple, np.round(H.A, 12) + 0.0), np.round(H.b, 12)))
    assert rows == [((-1.0, 0.0), 1.0), ((0.0, -1.0), 1.0), ((0.0, 1.0), 1.0), ((1.0, 0.0), 1.0)]
    tri = hull_hrep(np.array([[0.0, 0.0, 2.0], [1.0, 0.0, 2.0], [0.0, 1.0, 2.0]]))  # flat: 3 edges + z = 2
    assert tri.A.shape == (5, 3)
    P = Polytope(tri.A, tri.b)
    assert P.contains([0.25, 0.25, 2.0]) and not P.contains([0.25, 0.25, 2.01])
    with pytest.raises(ValueError, match="V: qhull could not build the hull of 3 points"):
        hull_facets(np.array([[0.0, 0.0], [1.0, 1.0], [2.0, 2.0]]))


def test_vertex_units_exact(monkeypatch: pytest.MonkeyPatch) -> None:
    from rvhmpc.sets import vertices
    from rvhmpc.sets.chebyshev import ChebyshevBall
    from rvhmpc.sets.hrep import HRep, normalize_rows

    V = np.array([[0.0, 0.0], [1e-10, 0.0], [1.0, 0.0], [1.0, 0.0]])
    np.testing.assert_array_equal(vertices.unique_points(V, 1e-9), [[0.0, 0.0], [1.0, 0.0]])
    sq = np.array([[1.0, 1.0], [-1.0, -1.0], [1.0, -1.0], [-1.0, 1.0]])
    np.testing.assert_array_equal(vertices.order_ccw(sq), [[-1, -1], [1, -1], [1, 1], [-1, 1]])
    np.testing.assert_array_equal(vertices.order_ccw(sq[:2]), sq[:2])
    box = HRep(np.vstack([np.eye(2), -np.eye(2)]), np.ones(4))
    assert same_points(vertices.enumerate_vertices(box, 1.0), sq)
    assert same_points(vertices.halfspace_vertices(box, np.zeros(2), 1.0), sq)
    assert vertices.halfspace_vertices(box, np.array([3.0, 0.0]), 1.0) is None  # not an interior point
    hexa = Polytope.from_vertices(hexagon())  # opposite-ish edges meet outside, >= 0.87 beyond an edge
    assert same_points(vertices.enumerate_vertices(normalize_rows(hexa.A, hexa.b), 1.0), hexagon())
    cut = normalize_rows(np.vstack([box.A, [[1.0, 1.0]]]), np.concatenate([box.b, [1.9]]))
    corners = [[-1, -1], [1, -1], [1, 0.9], [0.9, 1], [-1, 1]]  # (1, 1) is basic but 0.07 outside
    assert same_points(vertices.enumerate_vertices(cut, 1.0), corners)
    slab = HRep(np.array([[1.0, 0.0], [-1.0, 0.0]]), np.ones(2))
    assert vertices.enumerate_vertices(slab, 1.0).shape == (0, 2)  # no two independent rows
    # the reduction path: too many row subsets, redundant rows dropped first (here every C(m, 3) > 1)
    seg = rot_x(0.3) @ Polytope.box([0.0, 0.0, -0.1], [0.0, 0.0, 0.1])
    extra = np.random.default_rng(6).normal(size=(5, 3))
    H = normalize_rows(np.vstack([seg.A, extra]), np.concatenate([seg.b, seg.support(extra) + 0.3]))
    calls = []
    real = vertices.irredundant_rows
    monkeypatch.setattr(vertices, "MAX_VERTEX_BASES", 1)
    monkeypatch.setattr(vertices, "irredundant_rows", lambda A, b: calls.append(A.shape) or real(A, b))
    got = vertices.polytope_vertices(H, ChebyshevBall(np.zeros(3), 0.0), 1.0)
    assert calls == [(H.A.shape[0], 3)]
    assert same_points(got, seg.vertices())


def test_chebyshev_ball_lp_exact() -> None:
    from rvhmpc.sets.chebyshev import chebyshev_ball
    from rvhmpc.sets.hrep import HRep, normalize_rows

    ball = chebyshev_ball(normalize_rows(np.vstack([np.eye(2), -np.eye(2)]), np.array([3.0, 3.0, 1.0, 1.0])))
    assert ball.radius == pytest.approx(2.0)
    np.testing.assert_allclose(ball.center, [1.0, 1.0], atol=1e-9)
    assert not ball.center.flags.writeable
    with pytest.raises(ValueError, match="whole space"):
        chebyshev_ball(HRep.whole(2))
    with pytest.raises(ValueError, match="every radius"):
        chebyshev_ball(HRep(np.array([[1.0, 0.0]]), np.array([0.0])))
    with pytest.raises(ValueError, match="empty"):
        chebyshev_ball(HRep(np.array([[1.0], [-1.0]]), np.array([0.0, -1.0])))


def test_chebyshev_ball_matches_an_independent_solver() -> None:
    """The LP of Boyd & Vandenberghe Sec. 8.5.1 written in cvxpy and solved by Clarabel."""
    cp = pytest.importorskip("cvxpy")
    rng = np.random.default_rng(7)
    for _ in range(5):
        P = Polytope.from_vertices(rng.normal(size=(9, 3)))
        c, r = cp.Variable(3), cp.Variable()
        norms = np.linalg.norm(P.A, axis=1)
        cp.Problem(cp.Maximize(r), [P.A @ c + r * norms <= P.b]).solve(solver="CLARABEL")
        assert P.chebyshev_ball().radius == pytest.approx(float(r.value), abs=1e-7)
        assert np.all(P.A @ P.chebyshev_center() + P.chebyshev_ball().radius * norms <= P.b + 1e-9)


def test_pontryagin_difference_matches_its_definition() -> None:
    """x in P - Q iff x + q in P for every vertex q of Q (Sec. II), checked on random points."""
    rng = np.random.default_rng(8)
    P = Polytope.from_vertices(rng.normal(size=(10, 3)) * 2.0)
    Q = Polytope.from_vertices(rng.normal(size=(6, 3)) * 0.2)
    Z = P - Q
    X = rng.uniform(-2.0, 2.0, size=(400, 3))
    by_rows = Z.contains(X, tol=0.0)
    by_def = np.array([bool(np.all(P.contains(x + Q.vertices(), tol=0.0))) for x in X])
    np.testing.assert_array_equal(by_rows, by_def)
    assert 20 < by_rows.sum() < 380  # both answers occur


def test_algebra_functions_return_rows_and_leave_operands_alone(square: Polytope) -> None:
    from rvhmpc.sets import algebra

    A0, b0 = square.A.copy(), square.b.copy()
    H = algebra.translation(square, [2.0, -1.0])
    np.testing.assert_array_equal(H.A, square.A)
    np.testing.assert_array_equal(H.b, square.b + square.A @ np.array([2.0, -1.0]))
    Hs = algebra.minkowski_sum(square, square)
    assert Polytope(Hs.A, Hs.b).equals(Polytope.box([-2.0, -2.0], [2.0, 2.0]))
    Hd = algebra.pontryagin_difference(square, Ellipsoid(np.eye(2) * 4.0))
    np.testing.assert_allclose(Hd.b, square.b - 0.5)
    np.testing.assert_array_equal(square.A, A0)
    np.testing.assert_array_equal(square.b, b0)


def test_point_validation_names_the_field(square: Polytope) -> None:
    from rvhmpc.sets.checks import points

    X, single = points([1.0, 2.0], 2, "x")
    assert single and X.shape == (1, 2)
    X, single = points(np.zeros((3, 2)), 2, "x")
    assert not single and X.shape == (3, 2)
    with pytest.raises(ValueError, match=r"x must have shape \(2,\) or \(k, 2\)"):
        square.contains([1.0, 2.0, 3.0])
    with pytest.raises(ValueError, match=r"x must be finite, but x\[0, 1\] is NaN"):
        square.contains(np.array([[0.0, np.nan]]))
    with pytest.raises(ValueError, match="A must be a numeric array"):
        Polytope([["a"]], [1.0])


def test_sets_modules_import_only_those_below_them() -> None:
    """The order of the table in rvhmpc.sets' docstring is the import order (no cycle inside the package)."""
    import ast
    from pathlib import Path

    from rvhmpc import sets

    order = [line.split("``")[1] for line in (sets.__doc__ or "").splitlines() if line.startswith("``")]
    assert order[0] == "polytope" and order[-1] == "ellipsoid"
    root = Path(sets.__file__).parent
    assert {p.stem for p in root.glob("*.py")} - {"__init__"} == set(order)
    for k, name in enumerate(order):
        tree = ast.parse((root / f"{name}.py").read_text())
        used = {
            node.module.rsplit(".", 1)[1]
            for node in ast.walk(tree)
            if isinstance(node, ast.ImportFrom) and (node.module or "").startswith("rvhmpc.sets.")
        }
        later = set(order[k + 1 :])
        assert used <= later, f"{name} imports {sorted(used - later)} from above it"
