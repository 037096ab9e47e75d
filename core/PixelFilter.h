#pragma once
/// @file PixelFilter.h
/// @brief Separable reconstruction filters measured in pixels (box, triangle, Gaussian).

#include <iosfwd>
#include <string>

namespace dsm {

/// The shape of a pixel filter.
enum class FilterType {
    Box,      ///< 1 inside the footprint, 0 outside
    Triangle, ///< a tent falling linearly to 0 at the radius ("bilinear" at width 2)
    Gaussian, ///< exp(-alpha (d / radius)^2), shifted down to reach 0 at the radius
};

const char* toString(FilterType type);

/// @brief A separable filter of a given total width in pixels: weight(dx, dy) = w(dx) w(dy).
///
/// Offsets are measured from the filter centre to the sample (or pixel centre), in pixels.
/// The footprint is the square of half-width radius() = width / 2. Weights are not
/// normalised: callers divide by the sum of the weights they used.
///
/// - Box: w(d) = 1 for -radius < d <= radius, else 0. The interval is half-open so that a
///   width-1 box at any position selects exactly one pixel centre (the pixel containing
///   the position), never two.
/// - Triangle: w(d) = max(0, 1 - |d| / radius). At width 2 (radius 1) a lookup with it is
///   exact bilinear interpolation between the four nearest pixel centres.
/// - Gaussian: w(d) = max(0, exp(-alpha (d / radius)^2) - exp(-alpha)), alpha = 2 by default,
///   so it is continuous at the radius. The falloff is measured in radii, so the width is the
///   footprint and a wider filter is proportionally softer (as OpenImageIO's and RenderMan's
///   Gaussians: at width 2, pbrt-v3's alpha-2 Gaussian exactly).
///
/// @code
/// PixelFilter f = PixelFilter::parse("gaussian", 3.0);
/// double w = f.weight(0.5, -1.0);
/// @endcode
class PixelFilter
{
public:
    /// The largest accepted width, in pixels; wider footprints are almost certainly a unit
    /// mistake and would make lookups loop over billions of pixels.
    static constexpr double MAX_WIDTH = 1024.0;
    static constexpr double DEFAULT_GAUSSIAN_ALPHA = 2.0;

    /// A width-1 box: one pixel, no filtering.
    PixelFilter() = default;

    /// @throw ValueError if width is not finite and in (0, MAX_WIDTH], or alpha is not
    ///        finite and > 0 (alpha is dimensionless: the falloff per radius squared)
    PixelFilter(FilterType type, double width, double gaussianAlpha = DEFAULT_GAUSSIAN_ALPHA);

    /// @brief A filter from its name: "box", "triangle" (or "bilinear", "tent"), "gaussian"
    /// (case-insensitive).
    /// @throw ValueError naming the accepted names if @a name is unknown, or on a bad width
    static PixelFilter parse(const std::string& name, double width);

    FilterType type() const { return mType; }
    double width() const { return mWidth; }
    double radius() const { return 0.5 * mWidth; }
    double gaussianAlpha() const { return mAlpha; }

    /// The one-dimensional weight at offset @a d pixels from the centre. Hot path: no checks.
    double weight1d(double d) const;
    /// The weight at offset (dx, dy) pixels from the centre: weight1d(dx) * weight1d(dy).
    double weight(double dx, double dy) const { return weight1d(dx) * weight1d(dy); }

    /// For debugging: type, width and the Gaussian's alpha.
    std::string toString() const;
    /// As users write it and maps record it (metadata `filter`, `lookup_filter`): "gaussian 2".
    std::string name() const;

    bool operator==(const PixelFilter& other) const
    {
        return mType == other.mType && mWidth == other.mWidth && mAlpha == other.mAlpha;
    }
    bool operator!=(const PixelFilter& other) const { return !(*this == other); }

private:
    FilterType mType = FilterType::Box;
    double mWidth = 1.0;
    double mAlpha = DEFAULT_GAUSSIAN_ALPHA;
    double mGaussianScale = 0.0; // alpha / radius^2: the falloff per pixel^2
    double mGaussianFloor = 0.0; // exp(-alpha), subtracted so w(radius) = 0
};

std::ostream& operator<<(std::ostream& os, const PixelFilter& filter);

} // namespace dsm
