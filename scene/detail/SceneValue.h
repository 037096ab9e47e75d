#pragma once
/// @file SceneValue.h
/// @brief Internals of scene/: a scene file's JSON values with their paths, for messages.
/// Private to scene/ (includes nlohmann/json): never include it from another module.

#include "core/Error.h"
#include "core/Math.h"
#include "surface/Geometry.h"

#include <nlohmann/json.hpp>

#include <cmath>
#include <initializer_list>
#include <sstream>
#include <string>
#include <vector>

namespace dsm {
namespace detail {

/// A JSON value for a message, shortened to 60 characters.
inline std::string describe(const nlohmann::json& j)
{
    std::string s = j.dump();
    return s.size() > 60 ? s.substr(0, 57) + "..." : s;
}

/// A SceneError whose message already names the scene file and the JSON path: passed on
/// as it is, never prefixed again (loading() below).
class LocatedSceneError : public SceneError
{
public:
    using SceneError::SceneError;
};

/// A JSON value with its path in the file, for messages that say where the problem is
/// ("scene.json: objects[2].opacity: expected a number in [0, 1] or [r, g, b], got 1.5").
class SceneValue
{
public:
    SceneValue(const nlohmann::json& j, std::string where, const std::string& file)
        : mJ(j), mPath(std::move(where)), mFile(file)
    {
    }

    /// Throws "file: path: what", or "file: what" for the top level (whose path is empty).
    [[noreturn]] void fail(const std::string& what) const
    {
        DSM_THROW(detail::LocatedSceneError, mFile << ": " << (mPath.empty() ? "" : mPath + ": ") << what);
    }

    const nlohmann::json& raw() const { return mJ; }
    const std::string& path() const { return mPath; }

    void requireObject() const
    {
        if (!mJ.is_object()) {
            fail("expected an object {...}, got " + describe(mJ));
        }
    }

    /// Refuses keys not in @a allowed: a typo must not be silently ignored.
    void onlyKeys(std::initializer_list<const char*> allowed) const
    {
        requireObject();
        for (auto it = mJ.begin(); it != mJ.end(); ++it) {
            bool known = false;
            std::string list;
            for (const char* k : allowed) {
                known = known || it.key() == k;
                list += std::string(list.empty() ? "" : ", ") + k;
            }
            if (!known) {
                DSM_THROW(detail::LocatedSceneError,
                          mFile << ": " << child(it.key()) << ": unknown key; expected one of: " << list);
            }
        }
    }

    bool has(const char* key) const { return mJ.is_object() && mJ.contains(key); }

    SceneValue at(const char* key) const
    {
        requireObject();
        if (!mJ.contains(key)) {
            fail(std::string("missing key \"") + key + "\"");
        }
        return SceneValue(mJ.at(key), child(key), mFile);
    }

    SceneValue at(std::size_t i) const { return SceneValue(mJ.at(i), mPath + "[" + std::to_string(i) + "]", mFile); }

    double number(double lo = -INFINITY, double hi = INFINITY, const char* range = nullptr) const
    {
        if (!mJ.is_number()) {
            fail("expected a number, got " + describe(mJ));
        }
        const double v = mJ.get<double>();
        if (!std::isfinite(v) || v < lo || v > hi) {
            std::ostringstream os;
            os << "expected a finite number" << (range ? std::string(" ") + range : std::string()) << ", got " << v;
            fail(os.str());
        }
        return v;
    }

    int integer(int lo, int hi) const
    {
        if (!mJ.is_number_integer()) {
            fail("expected a whole number, got " + describe(mJ));
        }
        const long long v = mJ.get<long long>();
        if (v < lo || v > hi) {
            fail("expected a whole number from " + std::to_string(lo) + " to " + std::to_string(hi) + ", got " +
                 std::to_string(v));
        }
        return static_cast<int>(v);
    }

    std::string string() const
    {
        if (!mJ.is_string()) {
            fail("expected a string, got " + describe(mJ));
        }
        return mJ.get<std::string>();
    }

    bool boolean() const
    {
        if (!mJ.is_boolean()) {
            fail("expected true or false, got " + describe(mJ));
        }
        return mJ.get<bool>();
    }

    std::vector<double> numbers(std::size_t n) const
    {
        if (!mJ.is_array() || mJ.size() != n) {
            fail("expected an array of " + std::to_string(n) + " numbers, got " + describe(mJ));
        }
        std::vector<double> out;
        for (std::size_t i = 0; i < n; ++i) {
            out.push_back(at(i).number());
        }
        return out;
    }

    Vec3 vec3() const
    {
        const auto v = numbers(3);
        return {v[0], v[1], v[2]};
    }

    /// A number, or [r, g, b], each in [lo, hi].
    Rgb rgb(double lo, double hi, const char* range) const
    {
        if (mJ.is_number()) {
            const float v = static_cast<float>(number(lo, hi, range));
            return {v, v, v};
        }
        if (!mJ.is_array() || mJ.size() != 3) {
            fail(std::string("expected a number ") + range + " or [r, g, b], got " + describe(mJ));
        }
        Rgb c;
        for (std::size_t i = 0; i < 3; ++i) {
            c[i] = static_cast<float>(at(i).number(lo, hi, range));
        }
        return c;
    }

    std::string child(const std::string& key) const { return mPath.empty() ? key : mPath + "." + key; }

private:
    const nlohmann::json& mJ;
    std::string mPath;
    const std::string& mFile;
};

/// @brief Runs a loader, prefixing its errors with where the object is in the scene file.
/// @throw LocatedSceneError naming @a v's path, or the loader's own when it already names one
template <class F> auto loading(const SceneValue& v, F&& f) -> decltype(f())
{
    try {
        return f();
    } catch (const LocatedSceneError&) { // already names the file and the path (a bad key's value)
        throw;
    } catch (const Error& e) { // scene, file, format and value errors alike
        v.fail(e.what());
    }
}

} // namespace detail
} // namespace dsm
