#pragma once
/// @file Math.h
/// @brief Small vector and matrix types for light-space transforms (double precision).

#include <array>
#include <cmath>
#include <iosfwd>
#include <string>

namespace dsm {

struct Vec3
{
    double x = 0, y = 0, z = 0;

    Vec3() = default;
    Vec3(double x_, double y_, double z_) : x(x_), y(y_), z(z_) {}

    double operator[](int i) const { return i == 0 ? x : (i == 1 ? y : z); }
    Vec3 operator+(const Vec3& b) const { return {x + b.x, y + b.y, z + b.z}; }
    Vec3 operator-(const Vec3& b) const { return {x - b.x, y - b.y, z - b.z}; }
    Vec3 operator-() const { return {-x, -y, -z}; }
    Vec3 operator*(double s) const { return {x * s, y * s, z * s}; }
    Vec3 operator/(double s) const { return {x / s, y / s, z / s}; }
    bool operator==(const Vec3& b) const { return x == b.x && y == b.y && z == b.z; }

    std::string toString() const;
};

inline Vec3 operator*(double s, const Vec3& v) { return v * s; }
inline double dot(const Vec3& a, const Vec3& b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
inline Vec3 cross(const Vec3& a, const Vec3& b)
{
    return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
}
inline double length(const Vec3& v) { return std::sqrt(dot(v, v)); }
inline Vec3 normalize(const Vec3& v) { return v / length(v); }

/// @brief A 4x4 matrix acting on column vectors: p' = M p. Row-major storage, m[row][col].
/// A rectangle of pixels [x0, x1) x [y0, y1); empty when either side is not positive.
struct PixelRect
{
    int x0 = 0, y0 = 0, x1 = 0, y1 = 0;
    bool empty() const { return x0 >= x1 || y0 >= y1; }
    bool contains(int x, int y) const { return x >= x0 && x < x1 && y >= y0 && y < y1; }
    /// The pixels both rectangles hold (empty if none).
    PixelRect intersect(const PixelRect& o) const
    {
        return {x0 > o.x0 ? x0 : o.x0, y0 > o.y0 ? y0 : o.y0, x1 < o.x1 ? x1 : o.x1, y1 < o.y1 ? y1 : o.y1};
    }
    long long area() const { return empty() ? 0 : static_cast<long long>(x1 - x0) * (y1 - y0); }
    bool operator==(const PixelRect& o) const { return x0 == o.x0 && y0 == o.y0 && x1 == o.x1 && y1 == o.y1; }
};

struct Matrix4
{
    std::array<std::array<double, 4>, 4> m{{{1, 0, 0, 0}, {0, 1, 0, 0}, {0, 0, 1, 0}, {0, 0, 0, 1}}};

    static Matrix4 identity() { return Matrix4(); }
    static Matrix4 translate(const Vec3& t);
    static Matrix4 scale(const Vec3& s);
    /// Rotation by @a degrees about @a axis (right-handed).
    static Matrix4 rotate(double degrees, const Vec3& axis);

    Matrix4 operator*(const Matrix4& b) const;
    bool operator==(const Matrix4& b) const { return m == b.m; }

    /// Transforms a point (w = 1) and divides by the resulting w.
    Vec3 transformPoint(const Vec3& p) const;
    /// Transforms a direction (w = 0).
    Vec3 transformVector(const Vec3& v) const;
    /// The inverse; throws ValueError if the matrix is singular.
    Matrix4 inverse() const;
    bool isFinite() const;

    std::string toString() const;
};

std::ostream& operator<<(std::ostream& os, const Vec3& v);
std::ostream& operator<<(std::ostream& os, const Matrix4& m);

} // namespace dsm
