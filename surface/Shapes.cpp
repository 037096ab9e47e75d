#include "surface/Shapes.h"

#include "core/Error.h"

#include <cmath>
#include <limits>
#include <unordered_map>

namespace dsm {

namespace {

constexpr double PI = 3.14159265358979323846;

bool finite(const Vec3& v) { return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z); }

void pushPoint(std::vector<float>& out, const Vec3& p)
{
    out.push_back(static_cast<float>(p.x));
    out.push_back(static_cast<float>(p.y));
    out.push_back(static_cast<float>(p.z));
}

/// SplitMix64 (Steele, Lea, Flood 2014): tiny, fully specified, identical on every platform.
class SplitMix64
{
public:
    explicit SplitMix64(std::uint64_t seed) : mState(seed) {}

    std::uint64_t next()
    {
        std::uint64_t z = (mState += 0x9E3779B97F4A7C15ull);
        z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
        z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
        return z ^ (z >> 31);
    }

    /// Uniform in [0, 1) with 53 random bits.
    double uniform() { return double(next() >> 11) * (1.0 / 9007199254740992.0); }

private:
    std::uint64_t mState;
};

} // namespace

void quadBasis(const Vec3& normal, Vec3& u, Vec3& v)
{
    const double len = length(normal);
    if (!finite(normal) || !(len > 0.0)) {
        DSM_THROW(ValueError, "normal " << normal << " has no direction; expected a finite non-zero vector");
    }
    const Vec3 n = normal / len;
    const Vec3 ref = std::abs(n.x) > 0.9 ? Vec3(0, 1, 0) : Vec3(1, 0, 0);
    u = normalize(ref - n * dot(ref, n));
    v = cross(n, u);
}

TriangleMesh makeQuad(const Vec3& center, const Vec3& normal, const std::array<double, 2>& size, const Rgb& opacity)
{
    if (!finite(center) || !(size[0] > 0.0) || !(size[1] > 0.0) || !std::isfinite(size[0]) ||
        !std::isfinite(size[1])) {
        DSM_THROW(ValueError, "quad at " << center << " of size " << size[0] << " x " << size[1]
                                         << ": expected a finite centre and finite sizes > 0");
    }
    Vec3 u, v;
    quadBasis(normal, u, v);
    const Vec3 a = u * (0.5 * size[0]);
    const Vec3 b = v * (0.5 * size[1]);
    TriangleMesh mesh;
    mesh.name = "quad";
    mesh.opacity = opacity;
    pushPoint(mesh.positions, center - a - b);
    pushPoint(mesh.positions, center + a - b);
    pushPoint(mesh.positions, center + a + b);
    pushPoint(mesh.positions, center - a + b);
    mesh.quads = {0, 1, 2, 3}; // (p1 - p0) x (p2 - p0) = size0 size1 (u x v), along the normal
    validate(mesh);
    return mesh;
}

TriangleMesh makeSphere(const Vec3& center, double radius, int subdivisions, const Rgb& opacity)
{
    if (!finite(center) || !(radius > 0.0) || !std::isfinite(radius) || subdivisions < 0 || subdivisions > 8) {
        DSM_THROW(ValueError, "sphere at " << center << " of radius " << radius << " with " << subdivisions
                                           << " subdivisions: expected a finite radius > 0 and 0..8 subdivisions");
    }
    // 1. The icosahedron on the unit sphere.
    const double t = (1.0 + std::sqrt(5.0)) / 2.0;
    std::vector<Vec3> dirs = {{-1, t, 0}, {1, t, 0}, {-1, -t, 0}, {1, -t, 0}, {0, -1, t}, {0, 1, t},
                              {0, -1, -t}, {0, 1, -t}, {t, 0, -1}, {t, 0, 1}, {-t, 0, -1}, {-t, 0, 1}};
    for (Vec3& d : dirs) {
        d = normalize(d);
    }
    std::vector<std::uint32_t> tris = {0, 11, 5, 0, 5,  1,  0, 1, 7, 0, 7,  10, 0, 10, 11, 1, 5, 9, 5, 11,
                                       4, 11, 10, 2, 10, 7, 6, 7, 1, 8, 3, 9,  4, 3,  4,  2, 3, 2, 6, 3,
                                       6, 8,  3, 8, 9,  4, 9, 5, 2, 4, 11, 6, 2, 10, 8,  6, 7, 9, 8, 1};
    // Make every face wind outward (its normal along its centroid), whatever the table says.
    for (std::size_t f = 0; f < tris.size(); f += 3) {
        const Vec3 &a = dirs[tris[f]], &b = dirs[tris[f + 1]], &c = dirs[tris[f + 2]];
        if (dot(cross(b - a, c - a), a + b + c) < 0.0) {
            std::swap(tris[f + 1], tris[f + 2]);
        }
    }
    // 2. Split each triangle into 4, sharing edge midpoints, keeping the winding.
    for (int level = 0; level < subdivisions; ++level) {
        std::unordered_map<std::uint64_t, std::uint32_t> midpoints;
        auto midpoint = [&](std::uint32_t i, std::uint32_t j) {
            const std::uint64_t key = (std::uint64_t(std::min(i, j)) << 32) | std::max(i, j);
            const auto it = midpoints.find(key);
            if (it != midpoints.end()) {
                return it->second;
            }
            const std::uint32_t index = static_cast<std::uint32_t>(dirs.size());
            dirs.push_back(normalize(dirs[i] + dirs[j]));
            midpoints.emplace(key, index);
            return index;
        };
        std::vector<std::uint32_t> next;
        next.reserve(tris.size() * 4);
        for (std::size_t f = 0; f < tris.size(); f += 3) {
            const std::uint32_t a = tris[f], b = tris[f + 1], c = tris[f + 2];
            const std::uint32_t ab = midpoint(a, b), bc = midpoint(b, c), ca = midpoint(c, a);
            next.insert(next.end(), {a, ab, ca, b, bc, ab, c, ca, bc, ab, bc, ca});
        }
        tris.swap(next);
    }
    // 3. Scale and place.
    TriangleMesh mesh;
    mesh.name = "sphere";
    mesh.opacity = opacity;
    mesh.positions.reserve(dirs.size() * 3);
    for (const Vec3& d : dirs) {
        pushPoint(mesh.positions, center + d * radius);
    }
    mesh.triangles = std::move(tris);
    validate(mesh);
    return mesh;
}

TriangleMesh makeBox(const Vec3& lo, const Vec3& hi, const Rgb& opacity)
{
    if (!finite(lo) || !finite(hi) || !(lo.x < hi.x) || !(lo.y < hi.y) || !(lo.z < hi.z)) {
        DSM_THROW(ValueError, "box from " << lo << " to " << hi << ": expected finite corners with lo < hi on every axis");
    }
    TriangleMesh mesh;
    mesh.name = "box";
    mesh.opacity = opacity;
    // Vertex i has x = hi.x if bit 0 of i is set, y = hi.y if bit 1, z = hi.z if bit 2.
    for (int i = 0; i < 8; ++i) {
        pushPoint(mesh.positions, {(i & 1) ? hi.x : lo.x, (i & 2) ? hi.y : lo.y, (i & 4) ? hi.z : lo.z});
    }
    // Two triangles per face, counter-clockwise seen from outside.
    mesh.triangles = {
        0, 2, 3, 0, 3, 1, // -z
        4, 5, 7, 4, 7, 6, // +z
        0, 4, 6, 0, 6, 2, // -x
        1, 3, 7, 1, 7, 5, // +x
        0, 1, 5, 0, 5, 4, // -y
        2, 6, 7, 2, 7, 3, // +y
    };
    validate(mesh);
    return mesh;
}

CurveSet makeProceduralHair(const ProceduralHairDesc& d)
{
    // 1. Check the description.
    const bool rect = d.emitter == ProceduralHairDesc::Emitter::Rectangle;
    const bool ok = d.strandCount > 0 && d.segmentsPerStrand > 0 && finite(d.center) && finite(d.bend) &&
                    std::isfinite(d.length) && d.length > 0.0 && d.lengthJitter >= 0.0 && d.lengthJitter <= 1.0 &&
                    d.directionJitter >= 0.0 && d.directionJitter <= PI && d.opacityJitter >= 0.0 &&
                    d.opacityJitter <= 1.0 && d.rootRadius >= 0.0 && std::isfinite(d.rootRadius) &&
                    d.tipRadius >= 0.0 && std::isfinite(d.tipRadius) &&
                    (rect ? (d.size[0] > 0.0 && d.size[1] > 0.0 && std::isfinite(d.size[0]) && std::isfinite(d.size[1]))
                          : (d.sphereRadius > 0.0 && std::isfinite(d.sphereRadius) && d.capAngleDegrees > 0.0 &&
                             d.capAngleDegrees <= 180.0));
    if (!ok) {
        DSM_THROW(ValueError, d.name << ": invalid procedural hair description: expected strandCount and "
                                        "segmentsPerStrand > 0, finite length > 0, radii >= 0, jitters in [0, 1] "
                                        "(directionJitter in [0, pi]) and a positive emitter size");
    }
    if (d.basis != CurveBasis::Linear && d.basis != CurveBasis::BSpline) {
        DSM_THROW(ValueError, d.name << ": procedural hair is linear or B-spline, not " << toString(d.basis));
    }
    const bool bspline = d.basis == CurveBasis::BSpline;
    const std::uint64_t perStrand = std::uint64_t(d.segmentsPerStrand) + (bspline ? 3 : 1);
    if (perStrand * d.strandCount > std::numeric_limits<std::uint32_t>::max()) {
        DSM_THROW(ValueError, d.name << ": " << d.strandCount << " strands of " << perStrand
                                     << " control vertices exceed 2^32 - 1 vertices");
    }
    Vec3 nu, nv;
    quadBasis(d.normal, nu, nv);
    const Vec3 n = normalize(d.normal);
    const double cosCap = std::cos(d.capAngleDegrees * PI / 180.0);

    CurveSet out;
    out.name = d.name;
    out.shape = d.shape;
    out.basis = d.basis;
    out.opacity = d.opacity;
    out.vertices.reserve(std::size_t(perStrand * d.strandCount * 4));
    out.segments.reserve(std::size_t(d.segmentsPerStrand) * d.strandCount);
    out.segmentStrand.reserve(std::size_t(d.segmentsPerStrand) * d.strandCount);
    if (d.opacityJitter > 0.0) {
        out.strandOpacity.reserve(d.strandCount);
    }

    SplitMix64 rng(d.seed);
    std::vector<Vec3> path(std::size_t(d.segmentsPerStrand) + 1);
    std::vector<float> strand;
    for (std::uint32_t s = 0; s < d.strandCount; ++s) {
        // 2. Six random numbers per strand, always drawn in this order.
        const double r0 = rng.uniform(), r1 = rng.uniform(), r2 = rng.uniform();
        const double r3 = rng.uniform(), r4 = rng.uniform(), r5 = rng.uniform();

        // 3. Root and growth direction.
        Vec3 root, dir;
        if (rect) {
            root = d.center + nu * ((r0 - 0.5) * d.size[0]) + nv * ((r1 - 0.5) * d.size[1]);
            dir = n;
        } else {
            const double cosTheta = 1.0 - r0 * (1.0 - cosCap); // uniform in area on the cap
            const double sinTheta = std::sqrt(std::max(0.0, 1.0 - cosTheta * cosTheta));
            const double phi = 2.0 * PI * r1;
            dir = n * cosTheta + (nu * std::cos(phi) + nv * std::sin(phi)) * sinTheta;
            root = d.center + dir * d.sphereRadius;
        }
        if (d.directionJitter > 0.0) {
            Vec3 du, dv;
            quadBasis(dir, du, dv);
            const double cosTilt = 1.0 - r3 * (1.0 - std::cos(d.directionJitter));
            const double sinTilt = std::sqrt(std::max(0.0, 1.0 - cosTilt * cosTilt));
            const double phi = 2.0 * PI * r4;
            dir = dir * cosTilt + (du * std::cos(phi) + dv * std::sin(phi)) * sinTilt;
        }
        const double len = d.length * (1.0 - d.lengthJitter * r2);

        // 4. Samples along the strand, then control vertices.
        for (std::size_t k = 0; k < path.size(); ++k) {
            const double t = double(k) / double(d.segmentsPerStrand);
            path[k] = root + dir * (len * t) + d.bend * (t * t);
        }
        const auto radiusAt = [&](double t) { return d.rootRadius + (d.tipRadius - d.rootRadius) * t; };
        strand.clear();
        const auto push = [&](const Vec3& p, double r) {
            pushPoint(strand, p);
            strand.push_back(static_cast<float>(std::max(0.0, r)));
        };
        const double dt = 1.0 / double(d.segmentsPerStrand);
        if (bspline) {
            push(path[0] * 2.0 - path[1], radiusAt(-dt)); // mirrored: the curve starts at the root
        }
        for (std::size_t k = 0; k < path.size(); ++k) {
            push(path[k], radiusAt(double(k) * dt));
        }
        if (bspline) {
            const std::size_t last = path.size() - 1;
            push(path[last] * 2.0 - path[last - 1], radiusAt(1.0 + dt));
        }
        const float strandOpacity = static_cast<float>(1.0 - d.opacityJitter * r5);
        out.addStrand(strand, d.opacityJitter > 0.0 ? strandOpacity : 1.0f);
    }
    validate(out);
    return out;
}

PointSet makeRandomPoints(std::uint64_t count, const Vec3& lo, const Vec3& hi, float radius, std::uint64_t seed,
                          PointShape shape)
{
    if (!(lo.x < hi.x && lo.y < hi.y && lo.z < hi.z) || !std::isfinite(length(hi - lo)) || !(radius >= 0.0f) ||
        !std::isfinite(radius) || count > (std::uint64_t(1) << 26)) {
        DSM_THROW(ValueError, "random points: expected a box with min < max, a finite radius >= 0 and at most 2^26 "
                              "points");
    }
    PointSet out;
    out.name = "random points";
    out.shape = shape;
    out.points.reserve(std::size_t(count) * 4);
    SplitMix64 rng(seed);
    for (std::uint64_t k = 0; k < count; ++k) {
        const double x = rng.uniform(), y = rng.uniform(), z = rng.uniform();
        out.points.insert(out.points.end(), {static_cast<float>(lo.x + x * (hi.x - lo.x)),
                                             static_cast<float>(lo.y + y * (hi.y - lo.y)),
                                             static_cast<float>(lo.z + z * (hi.z - lo.z)), radius});
    }
    return out;
}

} // namespace dsm
