#include "core/Math.h"

#include "core/Error.h"

#include <ostream>
#include <sstream>

namespace dsm {

std::string Vec3::toString() const
{
    std::ostringstream os;
    os.precision(17);
    os << '[' << x << ", " << y << ", " << z << ']';
    return os.str();
}

Matrix4 Matrix4::translate(const Vec3& t)
{
    Matrix4 r;
    r.m[0][3] = t.x;
    r.m[1][3] = t.y;
    r.m[2][3] = t.z;
    return r;
}

Matrix4 Matrix4::scale(const Vec3& s)
{
    Matrix4 r;
    r.m[0][0] = s.x;
    r.m[1][1] = s.y;
    r.m[2][2] = s.z;
    return r;
}

Matrix4 Matrix4::rotate(double degrees, const Vec3& axis)
{
    const Vec3 a = normalize(axis);
    const double theta = degrees * 3.14159265358979323846 / 180.0;
    const double s = std::sin(theta), c = std::cos(theta), t = 1.0 - c;
    Matrix4 r;
    r.m[0] = {t * a.x * a.x + c, t * a.x * a.y - s * a.z, t * a.x * a.z + s * a.y, 0};
    r.m[1] = {t * a.x * a.y + s * a.z, t * a.y * a.y + c, t * a.y * a.z - s * a.x, 0};
    r.m[2] = {t * a.x * a.z - s * a.y, t * a.y * a.z + s * a.x, t * a.z * a.z + c, 0};
    return r;
}

Matrix4 Matrix4::operator*(const Matrix4& b) const
{
    Matrix4 r;
    for (int i = 0; i < 4; ++i) {
        for (int j = 0; j < 4; ++j) {
            double sum = 0.0;
            for (int k = 0; k < 4; ++k) {
                sum += m[i][k] * b.m[k][j];
            }
            r.m[i][j] = sum;
        }
    }
    return r;
}

Vec3 Matrix4::transformPoint(const Vec3& p) const
{
    const double x = m[0][0] * p.x + m[0][1] * p.y + m[0][2] * p.z + m[0][3];
    const double y = m[1][0] * p.x + m[1][1] * p.y + m[1][2] * p.z + m[1][3];
    const double z = m[2][0] * p.x + m[2][1] * p.y + m[2][2] * p.z + m[2][3];
    const double w = m[3][0] * p.x + m[3][1] * p.y + m[3][2] * p.z + m[3][3];
    if (w == 1.0) {
        return {x, y, z};
    }
    return {x / w, y / w, z / w};
}

Vec3 Matrix4::transformVector(const Vec3& v) const
{
    return {m[0][0] * v.x + m[0][1] * v.y + m[0][2] * v.z, m[1][0] * v.x + m[1][1] * v.y + m[1][2] * v.z,
            m[2][0] * v.x + m[2][1] * v.y + m[2][2] * v.z};
}

Matrix4 Matrix4::inverse() const
{
    // Gauss-Jordan elimination with partial pivoting.
    double a[4][8];
    for (int i = 0; i < 4; ++i) {
        for (int j = 0; j < 4; ++j) {
            a[i][j] = m[i][j];
            a[i][j + 4] = i == j ? 1.0 : 0.0;
        }
    }
    for (int col = 0; col < 4; ++col) {
        int pivot = col;
        for (int r = col + 1; r < 4; ++r) {
            if (std::abs(a[r][col]) > std::abs(a[pivot][col])) {
                pivot = r;
            }
        }
        if (!(std::abs(a[pivot][col]) > 1e-300)) {
            DSM_THROW(ValueError, "matrix " << toString() << " is singular and has no inverse");
        }
        if (pivot != col) {
            for (int j = 0; j < 8; ++j) {
                std::swap(a[col][j], a[pivot][j]);
            }
        }
        const double inv = 1.0 / a[col][col];
        for (int j = 0; j < 8; ++j) {
            a[col][j] *= inv;
        }
        for (int r = 0; r < 4; ++r) {
            if (r != col && a[r][col] != 0.0) {
                const double f = a[r][col];
                for (int j = 0; j < 8; ++j) {
                    a[r][j] -= f * a[col][j];
                }
            }
        }
    }
    Matrix4 r;
    for (int i = 0; i < 4; ++i) {
        for (int j = 0; j < 4; ++j) {
            r.m[i][j] = a[i][j + 4];
        }
    }
    return r;
}

bool Matrix4::isFinite() const
{
    for (const auto& row : m) {
        for (double v : row) {
            if (!std::isfinite(v)) {
                return false;
            }
        }
    }
    return true;
}

std::string Matrix4::toString() const
{
    std::ostringstream os;
    os.precision(17);
    os << '[';
    for (int i = 0; i < 4; ++i) {
        os << (i ? ", [" : "[");
        for (int j = 0; j < 4; ++j) {
            os << (j ? ", " : "") << m[i][j];
        }
        os << ']';
    }
    os << ']';
    return os.str();
}

std::ostream& operator<<(std::ostream& os, const Vec3& v) { return os << v.toString(); }
std::ostream& operator<<(std::ostream& os, const Matrix4& m) { return os << m.toString(); }

} // namespace dsm
