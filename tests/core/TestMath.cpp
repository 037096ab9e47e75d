#include "core/Error.h"
#include "core/Math.h"

#include <catch2/catch.hpp>

using namespace dsm;

TEST_CASE("Matrix4: products, inverse and point transforms", "[core][math]")
{
    const Matrix4 m = Matrix4::translate({1, 2, 3}) * Matrix4::rotate(30, {0, 1, 1}) * Matrix4::scale({2, 3, 4});
    const Matrix4 inv = m.inverse();
    const Vec3 p(0.3, -1.2, 5.0);
    const Vec3 q = inv.transformPoint(m.transformPoint(p));
    CHECK(q.x == Approx(p.x));
    CHECK(q.y == Approx(p.y));
    CHECK(q.z == Approx(p.z));
    const Matrix4 id = m * inv;
    for (int i = 0; i < 4; ++i) {
        for (int j = 0; j < 4; ++j) {
            CHECK(id.m[i][j] == Approx(i == j ? 1.0 : 0.0).margin(1e-12));
        }
    }
    // A rotation of 90 degrees about z takes x to y.
    const Vec3 r = Matrix4::rotate(90, {0, 0, 1}).transformVector({1, 0, 0});
    CHECK(r.y == Approx(1.0));
    CHECK(r.x == Approx(0.0).margin(1e-12));
    CHECK_THROWS_AS(Matrix4::scale({1, 0, 1}).inverse(), ValueError);
    CHECK(m.isFinite());
}
