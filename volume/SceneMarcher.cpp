// The marcher of VolumeScene: spans of every volume along a ray, their union, and samples on
// a world-anchored lattice inside it. docs/VOLUME.md explains the rules; this file says why.

#include "core/Error.h"
#include "volume/detail/TrilinearSampler.h"
#include "volume/detail/VolumeData.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>

namespace dsm {
namespace detail {
namespace {

using Accessor = openvdb::FloatGrid::ConstUnsafeAccessor;

/// An interval of world t along the ray where one volume may have density.
struct Span
{
    double t0, t1;
    std::uint32_t volume;
};

/// Ray/box intersection in the box's space (slab test). The ray is p(t) = o + t d for the
/// same t as in world space (an affine map keeps the parameter), d need not be unit.
bool slab(const Vec3& o, const Vec3& d, const Vec3& lo, const Vec3& hi, double& t0, double& t1)
{
    for (int a = 0; a < 3; ++a) {
        if (d[a] == 0.0) {
            if (o[a] < lo[a] || o[a] > hi[a]) {
                return false;
            }
            continue;
        }
        const double inv = 1.0 / d[a];
        double ta = (lo[a] - o[a]) * inv, tb = (hi[a] - o[a]) * inv;
        if (ta > tb) {
            std::swap(ta, tb);
        }
        t0 = std::max(t0, ta);
        t1 = std::min(t1, tb);
        if (!(t0 < t1)) {
            return false;
        }
    }
    return t0 < t1;
}

class SceneMarcher final : public VolumeMarcher
{
public:
    SceneMarcher(const VolumeList& volumes, int channels, const std::vector<double>& steps,
                 const VolumeMarchOptions& options)
        : mChannels(channels), mOptions(options)
    {
        mStates.reserve(volumes.size());
        for (std::size_t i = 0; i < volumes.size(); ++i) {
            const auto& v = volumes[i];
            State s;
            s.data = v;
            s.step = steps[i];
            if (v->kind == VolumeData::Kind::Grid && v->hasDensity) {
                // Shallow copies: the mask tree stays the master's, the accessors are ours.
                s.intersector = std::make_unique<GridIntersector>(*v->intersector);
                s.accessor = std::make_unique<Accessor>(v->grid->getConstUnsafeAccessor());
            }
            mStates.push_back(std::move(s));
        }
    }

    void march(const Ray& ray, VolumeTransmittanceBuilder& builder) override;

    const VolumeMarchStats& stats() const override { return mStats; }

private:
    struct State
    {
        std::shared_ptr<const VolumeData> data;
        std::unique_ptr<GridIntersector> intersector;
        std::unique_ptr<Accessor> accessor;
        openvdb::Vec3d origin = openvdb::Vec3d(0.0); ///< the ray in local space...
        openvdb::Vec3d dir = openvdb::Vec3d(0.0);    ///< ...per unit of world t
        float sigma[MAX_CHANNELS] = {0, 0, 0}; ///< extinction per unit depth per unit density, this ray
        double step = 0; ///< its lattice spacing, world units
    };

    void collectSpans(const Ray& ray);
    /// Sums the extinction of the volumes in mActive at world t into out.
    inline void sigmaAt(double t, float* out);
    /// Looks up the extinction at mBatchT[0 .. count) into mBatchSigma.
    void sigmaBatch(int count);
    /// Samples at t and feeds the builder; false once the builder says stop.
    inline bool sample(double t, VolumeTransmittanceBuilder& builder)
    {
        float sigma[MAX_CHANNELS];
        sigmaAt(t, sigma);
        ++mStats.samples;
        return feed(t, sigma, builder);
    }
    /// Feeds one sample to the builder; false once the builder says stop.
    ///
    /// Where extinction is 0, T does not change and needs no node: of a run of empty samples
    /// only the first (it closes the trapezoid after the last non-empty sample) and the last
    /// (it opens the one before the next) matter, and the builder would keep just those two
    /// nodes anyway. So the others are never passed to it, which saves its exp() and node
    /// bookkeeping; the last of a run is held back until the next non-empty sample, and
    /// dropped at the end of a segment (T is constant after a function's last node). A ray
    /// through empty leaves only therefore gives an empty function (T = 1 everywhere).
    inline bool feed(double t, const float* sigma, VolumeTransmittanceBuilder& builder)
    {
        bool any = false;
        for (int c = 0; c < mRayChannels; ++c) {
            any = any || sigma[c] > 0.0f;
        }
        if (!any) {
            if (mLastFedEmpty) {
                mPendingT = t;
                mPending = true;
                return true;
            }
            mLastFedEmpty = true;
            return builder.addSample(mDepthOffset + t * mDepthScale, sigma);
        }
        if (mPending) {
            const float zero[MAX_CHANNELS] = {0.0f, 0.0f, 0.0f};
            builder.addSample(mDepthOffset + mPendingT * mDepthScale, zero); // cannot reach the cutoff: T unchanged
            mPending = false;
        }
        mLastFedEmpty = false;
        return builder.addSample(mDepthOffset + t * mDepthScale, sigma);
    }

    int mChannels;
    VolumeMarchOptions mOptions;
    VolumeMarchStats mStats;
    std::vector<State> mStates;
    // Per-ray scratch, kept to avoid allocating per ray.
    std::vector<Span> mSpans;
    std::vector<IndexRay::TimeSpan> mHits;
    std::vector<double> mBoundaries;
    std::vector<std::uint32_t> mActive;
    std::vector<std::uint32_t> mPrevActive;
    int mRayChannels = 1;
    double mDepthScale = 1.0;
    double mDepthOffset = 0.0; // the ray's depth at t = 0
    static constexpr int BATCH = 16;
    double mBatchT[BATCH];
    float mBatchSigma[BATCH * MAX_CHANNELS];
    bool mLastFedEmpty = true; ///< the builder's last sample (this segment) had no extinction
    bool mPending = false;     ///< an empty sample waits at mPendingT (this segment)
    double mPendingT = 0.0;
};

void SceneMarcher::collectSpans(const Ray& ray)
{
    mSpans.clear();
    const double big = 1e300; // OpenVDB rays want finite times
    for (std::size_t i = 0; i < mStates.size(); ++i) {
        State& s = mStates[i];
        const VolumeData& v = *s.data;
        if (!v.hasDensity) {
            continue;
        }
        const Vec3 o = v.worldToLocal.transformPoint(ray.origin);
        const Vec3 d = v.worldToLocal.transformVector(ray.direction);
        s.origin = openvdb::Vec3d(o.x, o.y, o.z);
        s.dir = openvdb::Vec3d(d.x, d.y, d.z);
        for (int c = 0; c < mRayChannels; ++c) {
            // The builder integrates over depth z = t * depthScale, extinction is per world
            // unit along the ray: tau = integral sigma dt = integral (sigma / depthScale) dz.
            s.sigma[c] = static_cast<float>(static_cast<double>(v.sigma[c]) / mDepthScale);
        }
        const auto index = static_cast<std::uint32_t>(i);
        if (v.kind == VolumeData::Kind::Grid && mOptions.skipEmptySpace) {
            // The intersector wants a unit direction: its time is world t times the length
            // of the direction in index space (non-uniform scale makes it depend on the ray).
            const double len = length(d);
            const double t0 = std::max(ray.tMin * len, -big), t1 = std::min(ray.tMax * len, big);
            if (!(t0 < t1)) {
                continue;
            }
            // OpenVDB's rays require positive times (it asserts so): start the index ray
            // earlier along its line when tMin is 0, and shift the span times back.
            const double shift = t0 > 0.0 ? 0.0 : 1.0 - t0;
            const openvdb::Vec3d unit = s.dir / len;
            const IndexRay indexRay(s.origin - unit * shift, unit, t0 + shift, t1 + shift);
            if (!s.intersector->setIndexRay(indexRay)) {
                continue;
            }
            s.intersector->hits(mHits);
            for (const auto& h : mHits) {
                const double a = std::max((h.t0 - shift) / len, ray.tMin);
                const double b = std::min((h.t1 - shift) / len, ray.tMax);
                if (a < b) {
                    mSpans.push_back({a, b, index});
                }
            }
        } else {
            double a = ray.tMin, b = ray.tMax;
            if (slab(o, d, v.localMin, v.localMax, a, b)) {
                mSpans.push_back({a, b, index});
            }
        }
    }
}

inline void SceneMarcher::sigmaAt(double t, float* out)
{
    for (int c = 0; c < mRayChannels; ++c) {
        out[c] = 0.0f;
    }
    for (const std::uint32_t i : mActive) {
        State& s = mStates[i];
        if (s.data->kind == VolumeData::Kind::Grid) {
            const float density = sampleTrilinear(*s.accessor, s.origin + s.dir * t);
            for (int c = 0; c < mRayChannels; ++c) {
                out[c] += density * s.sigma[c];
            }
        } else {
            for (int c = 0; c < mRayChannels; ++c) {
                out[c] += s.sigma[c];
            }
        }
    }
}

void SceneMarcher::sigmaBatch(int count)
{
    mStats.samples += static_cast<std::uint64_t>(count);
    if (mActive.size() == 1 && mStates[mActive[0]].data->kind == VolumeData::Kind::Grid) {
        // The common case, one grid: a tight loop the compiler keeps in registers.
        State& s = mStates[mActive[0]];
        Accessor& acc = *s.accessor;
        const openvdb::Vec3d o = s.origin, d = s.dir;
        float density[BATCH];
        for (int i = 0; i < count; ++i) {
            density[i] = sampleTrilinear(acc, o + d * mBatchT[i]);
        }
        for (int i = 0; i < count; ++i) {
            for (int c = 0; c < mRayChannels; ++c) {
                mBatchSigma[i * MAX_CHANNELS + c] = density[i] * s.sigma[c];
            }
        }
        return;
    }
    for (int i = 0; i < count; ++i) {
        sigmaAt(mBatchT[i], mBatchSigma + i * MAX_CHANNELS);
    }
}

void SceneMarcher::march(const Ray& ray, VolumeTransmittanceBuilder& builder)
{
    mRayChannels = builder.channels();
    if (mRayChannels < mChannels) {
        DSM_THROW(ValueError, "the volumes have " << mChannels << " channels (RGB extinction) but the builder has "
                                                  << mRayChannels << ": make it with VolumeSource::channels()");
    }
    mDepthScale = ray.depthScale;
    mDepthOffset = ray.depthOffset;
    collectSpans(ray);
    if (mSpans.empty()) {
        return;
    }
    ++mStats.rays;
    std::sort(mSpans.begin(), mSpans.end(), [](const Span& a, const Span& b) {
        return a.t0 < b.t0 || (a.t0 == b.t0 && (a.t1 < b.t1 || (a.t1 == b.t1 && a.volume < b.volume)));
    });

    // The lattice is anchored in world space: samples where the ray's world point projects
    // onto its direction at a multiple of h, t_k = k h - dot(origin, direction). Moving the
    // origin along the ray, or a span's start, moves no sample. h is the finest step of the
    // volumes present in a piece (each volume may have its own).
    const double ref = dot(ray.origin, ray.direction);

    const std::size_t n = mSpans.size();
    std::size_t first = 0;
    while (first < n) {
        // 1. The union: a group of spans that overlap or touch, [groupStart, groupEnd].
        std::size_t last = first + 1;
        double groupEnd = mSpans[first].t1;
        while (last < n && mSpans[last].t0 <= groupEnd) {
            groupEnd = std::max(groupEnd, mSpans[last].t1);
            ++last;
        }
        // 2. Inside it, the boundaries of its spans cut it into pieces where the set of
        // volumes is constant.
        mBoundaries.clear();
        for (std::size_t i = first; i < last; ++i) {
            mBoundaries.push_back(mSpans[i].t0);
            mBoundaries.push_back(mSpans[i].t1);
        }
        std::sort(mBoundaries.begin(), mBoundaries.end());
        mBoundaries.erase(std::unique(mBoundaries.begin(), mBoundaries.end()), mBoundaries.end());

        builder.beginSegment();
        mLastFedEmpty = true; // nothing to close in a new segment
        mPending = false;     // an empty sample of an earlier segment does not start this one
        mPrevActive.clear();
        for (std::size_t p = 0; p + 1 < mBoundaries.size(); ++p) {
            const double a = mBoundaries[p], b = mBoundaries[p + 1];
            mActive.clear();
            for (std::size_t i = first; i < last; ++i) {
                if (mSpans[i].t0 <= a && mSpans[i].t1 >= b) {
                    mActive.push_back(mSpans[i].volume);
                }
            }
            std::sort(mActive.begin(), mActive.end()); // a fixed summation order
            double h = std::numeric_limits<double>::infinity();
            for (const std::uint32_t i : mActive) {
                h = std::min(h, mStates[i].step);
            }
            // Lattice points closer than this to a piece boundary are dropped: the boundary
            // sample is there already, and the two would make a node pair in float depth.
            const double margin = 1e-5 * h;
            // 3. Entry of the piece: at a boundary inside the group the set changes, so the
            // left limit (end of the previous piece) and the right limit are both sampled at
            // the same depth: a jump in extinction is integrated exactly.
            if (p == 0 || mActive != mPrevActive) {
                if (!sample(a, builder)) {
                    ++mStats.earlyExits;
                    return;
                }
            }
            // 4. The lattice strictly inside the piece.
            double k = std::floor((a + ref) / h) + 1.0;
            double t = k * h - ref;
            while (t <= a + margin) {
                k += 1.0;
                t = k * h - ref;
            }
            // Densities are looked up a batch at a time, then fed to the builder: the lookups
            // are independent, so the CPU overlaps them (one at a time, each waited for the
            // builder's exp and node append). Early exit is still tested at every sample; it
            // wastes at most one batch of lookups.
            while (t < b - margin) {
                int count = 0;
                for (; count < BATCH && t < b - margin; ++count, k += 1.0, t = k * h - ref) {
                    mBatchT[count] = t;
                }
                sigmaBatch(count);
                for (int i = 0; i < count; ++i) {
                    if (!feed(mBatchT[i], mBatchSigma + i * MAX_CHANNELS, builder)) {
                        ++mStats.earlyExits;
                        return;
                    }
                }
            }
            // 5. Exit of the piece, exact.
            if (!sample(b, builder)) {
                ++mStats.earlyExits;
                return;
            }
            std::swap(mPrevActive, mActive);
        }
        first = last;
    }
}

} // namespace

std::unique_ptr<VolumeMarcher> makeSceneMarcher(const VolumeList& volumes, int channels,
                                                const std::vector<double>& steps, const VolumeMarchOptions& options)
{
    return std::make_unique<SceneMarcher>(volumes, channels, steps, options);
}

} // namespace detail
} // namespace dsm
