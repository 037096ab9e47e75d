#include "core/PixelFilter.h"

#include "core/Error.h"
#include "core/Strings.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <ostream>
#include <sstream>

namespace dsm {

const char* toString(FilterType type)
{
    switch (type) {
    case FilterType::Box: return "box";
    case FilterType::Triangle: return "triangle";
    case FilterType::Gaussian: return "gaussian";
    }
    return "unknown";
}

PixelFilter::PixelFilter(FilterType type, double width, double gaussianAlpha)
    : mType(type), mWidth(width), mAlpha(gaussianAlpha)
{
    if (!(std::isfinite(width) && width > 0.0 && width <= MAX_WIDTH)) {
        DSM_THROW(ValueError, "a " << dsm::toString(type) << " filter width of " << width
                                   << " pixels is invalid: expected a finite width in (0, " << MAX_WIDTH << "]");
    }
    if (!(std::isfinite(gaussianAlpha) && gaussianAlpha > 0.0)) {
        DSM_THROW(ValueError, "a Gaussian filter alpha of " << gaussianAlpha << " is invalid: expected a finite value > 0");
    }
    const double r = radius();
    mGaussianScale = mAlpha / (r * r);
    mGaussianFloor = std::exp(-mAlpha);
}

PixelFilter PixelFilter::parse(const std::string& name, double width)
{
    const std::string lower = lowerCase(name);
    if (lower == "box") {
        return PixelFilter(FilterType::Box, width);
    }
    if (lower == "triangle" || lower == "bilinear" || lower == "tent") {
        return PixelFilter(FilterType::Triangle, width);
    }
    if (lower == "gaussian") {
        return PixelFilter(FilterType::Gaussian, width);
    }
    DSM_THROW(ValueError, "unknown filter \"" << name << "\": expected box, triangle (or bilinear), or gaussian");
}

double PixelFilter::weight1d(double d) const
{
    const double r = radius();
    switch (mType) {
    case FilterType::Box:
        return (d > -r && d <= r) ? 1.0 : 0.0;
    case FilterType::Triangle:
        return std::max(0.0, 1.0 - std::abs(d) / r);
    case FilterType::Gaussian:
        if (std::abs(d) >= r) {
            return 0.0;
        }
        return std::max(0.0, std::exp(-mGaussianScale * d * d) - mGaussianFloor);
    }
    return 0.0;
}

std::string PixelFilter::toString() const
{
    std::ostringstream os;
    os << "PixelFilter(" << dsm::toString(mType) << ", width " << mWidth;
    if (mType == FilterType::Gaussian) {
        os << ", alpha " << mAlpha;
    }
    os << ")";
    return os.str();
}

std::string PixelFilter::name() const
{
    std::ostringstream os;
    os << dsm::toString(mType) << " " << mWidth;
    return os.str();
}

std::ostream& operator<<(std::ostream& os, const PixelFilter& filter)
{
    return os << filter.toString();
}

} // namespace dsm
