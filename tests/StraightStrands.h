#pragma once
// A straight strand along z in every curve basis, for the surface and bake tests: collinear,
// evenly spaced control vertices (a cubic segment through such points is the straight line
// between its ends; a Catmull-Rom segment runs between its middle two, a B-spline one between
// (B0 + 4 B1 + B2) / 6 and (B1 + 4 B2 + B3) / 6), each running from z = -2 to 2 when read in
// its own basis. Read in another basis they end elsewhere (these Bezier vertices as a B-spline
// end at +-0.67, the Catmull-Rom ones at +-1.67).

#include "surface/Geometry.h"

#include <utility>
#include <vector>

namespace dsm::test {

inline std::vector<std::pair<CurveBasis, std::vector<float>>> straightStrandsInEveryBasis()
{
    return {
        {CurveBasis::Linear, {-2, 2}},
        {CurveBasis::BSpline, {-4, -2, 0, 2, 4}},
        {CurveBasis::Bezier, {-2, -2.0f / 3, 2.0f / 3, 2}},
        {CurveBasis::CatmullRom, {-4, -2, 2, 4}},
    };
}

} // namespace dsm::test
