#include "surface/CurveLoader.h"

#include "core/Error.h"
#include "core/Strings.h"
#include "surface/CyHairReader.h"
#include "surface/EmbreeXmlReader.h"

namespace dsm {

CurveSet loadCurves(const std::string& path, const Matrix4& transform)
{
    if (isEmbreeXmlPath(path)) {
        return loadEmbreeXmlCurves(path, transform);
    }
    if (hasExtension(path, ".hair")) {
        return loadCyHair(path, transform);
    }
    DSM_THROW(SceneError, "cannot load curves '" << path << "': unknown extension '" << lowerExtension(path)
                                                 << "', expected .xml or .xml.gz (Embree) or .hair (Cem Yuksel)");
}

std::vector<CurveSet> loadCurveSets(const std::string& path, const Matrix4& transform)
{
    if (isEmbreeXmlPath(path)) {
        return loadEmbreeXmlCurveSets(path, transform);
    }
    std::vector<CurveSet> one;
    one.push_back(loadCurves(path, transform));
    return one;
}

} // namespace dsm
