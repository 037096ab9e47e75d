#include "volume/ProceduralSmoke.h"

#include "core/Error.h"
#include "core/SamplePattern.h"

#include <openvdb/openvdb.h>

#include <algorithm>
#include <cmath>

namespace dsm {

namespace {

// Value noise: random values at integer lattice points, smoothly interpolated. Deterministic
// from the seed on every platform (an integer hash, no std:: distributions).
class ValueNoise
{
public:
    explicit ValueNoise(std::uint32_t seed) : mSeed(seed) {}

    double operator()(double x, double y, double z) const
    {
        const double fx = std::floor(x), fy = std::floor(y), fz = std::floor(z);
        const int ix = static_cast<int>(fx), iy = static_cast<int>(fy), iz = static_cast<int>(fz);
        const double tx = smooth(x - fx), ty = smooth(y - fy), tz = smooth(z - fz);
        double c[2][2][2];
        for (int a = 0; a < 2; ++a) {
            for (int b = 0; b < 2; ++b) {
                for (int d = 0; d < 2; ++d) {
                    c[a][b][d] = lattice(ix + a, iy + b, iz + d);
                }
            }
        }
        auto lerp = [](double u, double v, double t) { return u + (v - u) * t; };
        const double x00 = lerp(c[0][0][0], c[1][0][0], tx), x10 = lerp(c[0][1][0], c[1][1][0], tx);
        const double x01 = lerp(c[0][0][1], c[1][0][1], tx), x11 = lerp(c[0][1][1], c[1][1][1], tx);
        return lerp(lerp(x00, x10, ty), lerp(x01, x11, ty), tz);
    }

    double fbm(double x, double y, double z) const
    {
        double sum = 0.0, amplitude = 0.5, frequency = 1.0;
        for (int octave = 0; octave < 4; ++octave) {
            sum += amplitude * (*this)(x * frequency, y * frequency, z * frequency);
            amplitude *= 0.5;
            frequency *= 2.03;
        }
        return sum / 0.9375; // in [0, 1]
    }

private:
    static double smooth(double t) { return t * t * (3.0 - 2.0 * t); }

    double lattice(int x, int y, int z) const
    {
        const std::uint32_t h = hash32(mSeed ^ hash32(static_cast<std::uint32_t>(x) ^
                                                      hash32(static_cast<std::uint32_t>(y) ^
                                                             hash32(static_cast<std::uint32_t>(z)))));
        return (h >> 8) * (1.0 / 16777216.0);
    }

    std::uint32_t mSeed;
};

} // namespace

std::uint64_t writeProceduralSmoke(const std::string& path, const ProceduralSmokeDesc& d)
{
    openvdb::initialize();
    if (!(d.voxelSize > 0.0) || !(d.height > 0.0) || !(d.radius > 0.0)) {
        DSM_THROW(ValueError, "procedural smoke needs a positive voxel size, height and radius");
    }
    const ValueNoise noise(d.seed);
    openvdb::FloatGrid::Ptr grid = openvdb::FloatGrid::create(0.0f);
    grid->setName("density");
    grid->setGridClass(openvdb::GRID_FOG_VOLUME);
    grid->setTransform(openvdb::math::Transform::createLinearTransform(d.voxelSize));
    auto accessor = grid->getAccessor();
    const double h = d.voxelSize;
    const int nx = static_cast<int>(std::ceil(2.6 * d.radius / h)) + 1;
    const int ny = static_cast<int>(std::ceil(d.height / h));
    const int ox = static_cast<int>(std::floor(d.base.x / h)), oy = static_cast<int>(std::floor(d.base.y / h)),
              oz = static_cast<int>(std::floor(d.base.z / h));
    for (int j = 0; j < ny; ++j) {
        const double y = (j + 0.5) * h; // height above the foot
        const double s = y / d.height;
        const double r = d.radius * (1.0 + s) * (0.85 + 0.3 * noise(0.0, y * 0.8, 5.0));
        // The plume drifts sideways as it rises.
        const double driftX = 0.35 * d.radius * s * s, driftZ = 0.2 * d.radius * std::sin(3.0 * s);
        for (int i = -nx; i <= nx; ++i) {
            for (int k = -nx; k <= nx; ++k) {
                const double x = i * h - driftX, z = k * h - driftZ;
                // A ragged outline: the radius wobbles with angle and height.
                const double angle = std::atan2(z, x);
                const double wobble = 0.75 + 0.5 * noise(2.0 * std::cos(angle) + 7.0, y * 2.5, 2.0 * std::sin(angle));
                const double q = std::sqrt(x * x + z * z) / (r * wobble);
                if (q >= 1.0) {
                    continue;
                }
                const double n = noise.fbm((x + d.base.x) * d.noiseScale, y * d.noiseScale * 0.7,
                                           (z + d.base.z) * d.noiseScale);
                // Fades in above the ground and out towards the top, so the plume has no hard lid.
                const double shape = (1.0 - q * q) * std::exp(-1.2 * s) * std::min(1.0, y / (0.1 * d.height)) *
                                     (1.0 - s * s);
                const double density = d.density * shape * std::max(0.0, 2.4 * n - 0.9);
                if (density > 1e-3) {
                    accessor.setValue(openvdb::Coord(ox + i, oy + j, oz + k), static_cast<float>(density));
                }
            }
        }
    }
    grid->setSaveFloatAsHalf(true);
    try {
        openvdb::io::File file(path);
        file.write({grid});
        file.close();
    } catch (const openvdb::Exception& e) {
        DSM_THROW(IoError, "cannot write '" << path << "': " << e.what());
    }
    return grid->activeVoxelCount();
}

} // namespace dsm
