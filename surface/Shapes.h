#pragma once
/// @file Shapes.h
/// @brief Built-in geometry: a quad, an icosphere, a box, and procedural hair.
///
/// For tests, examples and scenes that need no files. Everything is deterministic: the same
/// arguments give bit-identical results on every platform (the hair's random numbers come
/// from a fixed SplitMix64 generator, not from std:: distributions).

#include "core/Math.h"
#include "surface/Geometry.h"

#include <array>
#include <cstdint>
#include <string>

namespace dsm {

/// @brief The in-plane axes of a quad with the given normal: (u, v, n) is a right-handed
/// orthonormal frame.
///
/// u is world x projected onto the plane, unless |n.x| > 0.9, then world y projected: so a quad
/// facing +z spans x (u) and y (v); facing +y it spans x and -z; facing +x it spans y and z.
/// @throw ValueError if @a normal is zero or not finite
void quadBasis(const Vec3& normal, Vec3& u, Vec3& v);

/// @brief One quad (4 vertices, one entry in `quads`) centred at @a center, facing @a normal.
///
/// `size[0]` is its extent along u and `size[1]` along v of quadBasis(normal); the corners are
/// center -+ u size[0]/2 -+ v size[1]/2, wound counter-clockwise seen from the side @a normal
/// points to. Named "quad".
/// @throw ValueError if the normal is degenerate or a size is not finite and > 0
TriangleMesh makeQuad(const Vec3& center, const Vec3& normal, const std::array<double, 2>& size,
                      const Rgb& opacity = {1.0f, 1.0f, 1.0f});

/// @brief A closed icosphere: the icosahedron, each triangle split in 4 @a subdivisions times
/// (20 * 4^subdivisions triangles, at most 8 subdivisions), vertices pushed onto the sphere,
/// outward winding. Named "sphere".
/// @throw ValueError if the radius is not finite and > 0 or subdivisions > 8
TriangleMesh makeSphere(const Vec3& center, double radius, int subdivisions = 3,
                        const Rgb& opacity = {1.0f, 1.0f, 1.0f});

/// @brief An axis-aligned box: 8 vertices, 12 triangles, outward winding. Named "box".
/// @throw ValueError unless lo < hi on every axis (and finite)
TriangleMesh makeBox(const Vec3& lo, const Vec3& hi, const Rgb& opacity = {1.0f, 1.0f, 1.0f});

/// @brief What makeProceduralHair() grows.
struct ProceduralHairDesc
{
    enum class Emitter {
        Rectangle, ///< roots uniform on a rectangle (as makeQuad(center, normal, size)); grow along normal
        Sphere,    ///< roots uniform on a spherical cap around normal; grow outward
    };
    Emitter emitter = Emitter::Rectangle;
    Vec3 center{0, 0, 0};
    Vec3 normal{0, 0, 1};              ///< rectangle normal / cap axis, and the growth direction
    std::array<double, 2> size{1, 1};  ///< Rectangle: extents along quadBasis(normal)'s u and v
    double sphereRadius = 1.0;         ///< Sphere: radius of the emitting sphere
    double capAngleDegrees = 180.0;    ///< Sphere: half-angle of the cap (180 = whole sphere)
    std::uint32_t strandCount = 1000;
    std::uint32_t segmentsPerStrand = 4; ///< curve segments per strand
    double length = 1.0;                 ///< strand length before bending
    double lengthJitter = 0.0;           ///< each length is scaled by 1 - lengthJitter * U[0, 1)
    double directionJitter = 0.0;        ///< growth direction tilted by up to this many radians
    Vec3 bend{0, 0, 0};                  ///< tip displacement (e.g. gravity); point(t) += bend t^2
    double rootRadius = 0.01;
    double tipRadius = 0.005;            ///< radius varies linearly from root to tip
    double opacityJitter = 0.0;          ///< if > 0, strandOpacity = 1 - opacityJitter * U[0, 1)
    CurveShape shape = CurveShape::Flat;
    CurveBasis basis = CurveBasis::Linear;
    Rgb opacity{1.0f, 1.0f, 1.0f};
    std::uint64_t seed = 1;
    std::string name = "procedural hair";
};

/// @brief Grows strands from a rectangle or a spherical cap.
///
/// Each strand follows root + dir * length * t + bend * t^2 for t in [0, 1], sampled at
/// segmentsPerStrand + 1 evenly spaced t. Linear: those samples are the control vertices.
/// BSpline: one extra mirrored control vertex at each end (2 p0 - p1, 2 pn - pn-1), so the
/// curve starts exactly at the root and ends at the tip. Strand s consumes random numbers in a
/// fixed order from SplitMix64(seed), so equal descriptions give identical sets.
/// @throw ValueError for a count of 0, no segments, non-finite or non-positive sizes/length,
///        negative radii or jitters out of [0, 1], or more than 2^32 - 1 vertices
///
/// @code
/// ProceduralHairDesc d;
/// d.strandCount = 5000;
/// d.basis = CurveBasis::BSpline;
/// d.bend = {0, -0.3, 0};
/// CurveSet fur = makeProceduralHair(d);
/// @endcode
CurveSet makeProceduralHair(const ProceduralHairDesc& desc);

/// @brief @a count points uniformly distributed in the box [lo, hi], each of @a radius, from
/// @a seed (the same seed gives the same points): a dust cloud, for tests and scene files.
/// @throw ValueError for an empty box, a negative or non-finite radius, or more than 2^26 points
PointSet makeRandomPoints(std::uint64_t count, const Vec3& lo, const Vec3& hi, float radius, std::uint64_t seed,
                          PointShape shape = PointShape::Disc);

} // namespace dsm
