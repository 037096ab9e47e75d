#include "io/DeepTile.h"

#include "core/Error.h"

#include <algorithm>

namespace dsm {

void evaluatePixel(const PixelNodes& pixel, double z, float* out, EvaluationCursor& cursor,
                   Interpretation interpretation)
{
    evaluateNodes(pixel.depths, pixel.values, pixel.count, pixel.channels, z, out, cursor, interpretation);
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
