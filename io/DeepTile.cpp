#include "io/DeepTile.h"

#include "core/Error.h"

#include <algorithm>

namespace dsm {

namespace {

// The same bracket search as TransmittanceFunction::findSegment: gallop from the hint, then
// bisect. Returns the last node with depth <= z; the caller handles z before the first node.
std::uint32_t findNode(const float* depths, std::uint32_t n, double z, std::uint32_t hint)
{
    std::uint32_t lo = std::min(hint, n - 1);
    std::uint32_t hi;
    if (depths[lo] <= z) {
        std::uint32_t step = 1;
        hi = lo + 1;
        while (hi < n && depths[hi] <= z) {
            lo = hi;
            hi = std::min(n, hi + step);
            step *= 2;
        }
    } else {
        // depths[0] <= z is known, so this terminates at 0 at the latest.
        std::uint32_t step = 1;
        hi = lo;
        while (true) {
            const std::uint32_t next = hi > step ? hi - step : 0;
            if (depths[next] <= z) {
                lo = next;
                break;
            }
            hi = next;
            step *= 2;
        }
    }
    while (hi - lo > 1) {
        const std::uint32_t mid = lo + (hi - lo) / 2;
        if (depths[mid] <= z) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    return lo;
}

} // namespace

void evaluatePixel(const PixelNodes& pixel, double z, float* out, EvaluationCursor& cursor,
                   Interpretation interpretation)
{
    const std::uint32_t n = pixel.count;
    const int channels = pixel.channels;
    if (n == 0) {
        std::fill(out, out + channels, 1.0f);
        return;
    }
    // Written as !(z >= d0) so that a NaN depth lands here instead of searching forever.
    if (!(z >= pixel.depths[0])) {
        std::copy(pixel.values, pixel.values + channels, out);
        return;
    }
    const std::uint32_t hint = cursor.node < n ? static_cast<std::uint32_t>(cursor.node) : n - 1;
    const std::uint32_t i = findNode(pixel.depths, n, z, hint);
    cursor.node = i;
    const float* a = pixel.values + static_cast<std::size_t>(i) * static_cast<std::size_t>(channels);
    if (i + 1 == n || interpretation == Interpretation::Discrete) {
        std::copy(a, a + channels, out);
        return;
    }
    const double z0 = pixel.depths[i];
    const double z1 = pixel.depths[i + 1]; // > z >= z0
    const double t = (z - z0) / (z1 - z0);
    const float* b = a + channels;
    for (int c = 0; c < channels; ++c) {
        out[c] = static_cast<float>(a[c] + t * (static_cast<double>(b[c]) - a[c]));
    }
}

DeepTile::DeepTile(int x0, int y0, int width, int height, int channels, std::vector<std::uint32_t> pixelStarts,
                   std::vector<float> depths, std::vector<float> values)
    : mX0(x0), mY0(y0), mWidth(width), mHeight(height), mChannels(channels),
      mPixelStarts(std::move(pixelStarts)), mDepths(std::move(depths)), mValues(std::move(values))
{
    const std::size_t pixels = static_cast<std::size_t>(width) * static_cast<std::size_t>(height);
    if (width <= 0 || height <= 0 || (channels != 1 && channels != 3) || mPixelStarts.size() != pixels + 1 ||
        mPixelStarts.front() != 0 || mPixelStarts.back() != mDepths.size() ||
        mValues.size() != mDepths.size() * static_cast<std::size_t>(channels)) {
        DSM_THROW(ValueError, "DeepTile " << width << "x" << height << " with " << channels << " channels got "
                                          << mPixelStarts.size() << " pixel starts, " << mDepths.size()
                                          << " depths and " << mValues.size() << " values: inconsistent sizes");
    }
}

DeepTile DeepTile::emptyTile(int x0, int y0, int width, int height, int channels)
{
    const std::size_t pixels = static_cast<std::size_t>(width) * static_cast<std::size_t>(height);
    return DeepTile(x0, y0, width, height, channels, std::vector<std::uint32_t>(pixels + 1, 0), {}, {});
}

std::size_t DeepTile::byteSize() const
{
    return sizeof(DeepTile) + mPixelStarts.capacity() * sizeof(std::uint32_t) +
           (mDepths.capacity() + mValues.capacity()) * sizeof(float);
}

VisibilityFunction DeepTile::function(int lx, int ly) const
{
    if (lx < 0 || ly < 0 || lx >= mWidth || ly >= mHeight) {
        DSM_THROW(ValueError, "pixel (" << lx << ", " << ly << ") is outside the " << mWidth << "x" << mHeight
                                        << " tile at (" << mX0 << ", " << mY0 << ")");
    }
    const PixelNodes nodes = pixel(lx, ly);
    VisibilityFunction f(mChannels);
    f.reserve(nodes.count);
    for (std::uint32_t k = 0; k < nodes.count; ++k) {
        f.append(nodes.depths[k], nodes.values + static_cast<std::size_t>(k) * static_cast<std::size_t>(mChannels));
    }
    return f;
}

} // namespace dsm
