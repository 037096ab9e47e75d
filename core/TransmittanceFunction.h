#pragma once
/// @file TransmittanceFunction.h
/// @brief A piecewise-linear function of depth, for transmittance and visibility alike.

#include <cstddef>
#include <cstdint>
#include <iosfwd>
#include <string>
#include <vector>

namespace dsm {

/// The most channels a function carries: grey (1) or RGB (3).
constexpr int MAX_CHANNELS = 3;

/// How a function is read between its nodes (3Delight's `volumeinterpretation`).
enum class Interpretation {
    Continuous, ///< linear between nodes: smooth volumes and filtered coverage
    Discrete,   ///< the value of the last node at or before z: a staircase
};

const char* toString(Interpretation interpretation);

/// Where the last evaluation stopped. Lookups are spatially coherent, so starting the next
/// search from here is usually O(1). One cursor per thread and function; never shared.
struct EvaluationCursor
{
    std::size_t node = 0;
};

/// @brief Transmittance or visibility as a function of depth z along a light ray.
///
/// Nodes (z, value per channel) are sorted by depth; the function is linear between nodes, a
/// vertical step is two nodes at the same z, and it is constant before the first node and
/// after the last. An empty function is 1 everywhere (nothing blocks the light). Values are
/// meant to lie in [0, 1] and not to increase with depth; the builders in this module
/// guarantee both, and `validate()` checks them.
///
/// Depths and values are stored as float32, as in the DTEX file: depth keeps about 7
/// significant digits (a relative spacing of 2^-24, so 0.06 units at z = 1e6). Arithmetic on
/// them is done in double.
///
/// At a step (two nodes at one depth) evaluation returns the value after the step: a point
/// exactly on a surface is shadowed by it, which is why lookups take a depth bias.
///
/// @code
/// TransmittanceFunction t(1);
/// t.appendUniform(2.0f, 1.0f);   // fully lit up to z = 2
/// t.appendUniform(2.0f, 0.5f);   // a surface of opacity 0.5 at z = 2
/// float v = t.evaluate(3.0);  // 0.5
/// @endcode
class TransmittanceFunction
{
public:
    /// An empty function with @a channels channels (1 or 3).
    /// @throw ValueError if channels is not 1 or 3
    explicit TransmittanceFunction(int channels = 1);

    int channels() const { return mChannels; }
    std::size_t size() const { return mDepths.size(); }
    bool empty() const { return mDepths.empty(); }

    float depth(std::size_t i) const { return mDepths[i]; }
    float value(std::size_t i, int channel = 0) const { return mValues[i * mChannels + channel]; }
    /// The @c channels() values of node @a i.
    const float* values(std::size_t i) const { return mValues.data() + i * mChannels; }

    const std::vector<float>& depths() const { return mDepths; }
    /// All values, node-major: node i's channel c is at i * channels() + c.
    const std::vector<float>& valueData() const { return mValues; }

    /// Appends a node. Depths must not decrease (not checked here: see validate()).
    void append(float z, const float* values)
    {
        mDepths.push_back(z);
        mValues.push_back(values[0]);
        if (mChannels == 3) {
            mValues.push_back(values[1]);
            mValues.push_back(values[2]);
        }
    }
    /// Appends a node with the same value in every channel.
    void appendUniform(float z, float value)
    {
        mDepths.push_back(z);
        mValues.push_back(value);
        if (mChannels == 3) {
            mValues.push_back(value);
            mValues.push_back(value);
        }
    }
    void reserve(std::size_t nodes);
    /// Nodes the function holds memory for.
    std::size_t capacity() const { return mDepths.capacity(); }
    /// @brief Sets the node count, keeping the first min(size(), nodes) nodes (new ones are
    /// zero). With mutableDepths() and mutableValues(), lets a builder size a function once
    /// and write nodes by index instead of appending them one at a time.
    void resize(std::size_t nodes)
    {
        mDepths.resize(nodes);
        mValues.resize(nodes * static_cast<std::size_t>(mChannels));
    }
    float* mutableDepths() { return mDepths.data(); }
    /// Node-major, as valueData().
    float* mutableValues() { return mValues.data(); }
    /// Removes every node, keeping the memory for reuse.
    void clear();
    /// Removes every node and sets the channel count (1 or 3), keeping the memory.
    void reset(int channels);
    /// Removes the last node (must not be empty).
    void popBack();
    /// Overwrites node i's values.
    void setValues(std::size_t i, const float* values);

    /// @brief The value of channel @a channel at depth @a z.
    /// Hot path: no checks; channel must be < channels().
    float evaluate(double z, int channel = 0,
                   Interpretation interpretation = Interpretation::Continuous) const;

    /// @brief All channels at depth @a z into out[0 .. channels()-1], starting the search
    /// from @a cursor and leaving it at the node used. Hot path: no checks.
    void evaluate(double z, float* out, EvaluationCursor& cursor,
                  Interpretation interpretation = Interpretation::Continuous) const;

    /// The value just before depth z (the left limit: before any step at z).
    void evaluateBefore(double z, float* out) const;

    /// @brief Checks the invariants: finite, non-decreasing depths; finite values in [0, 1]
    /// that do not increase with depth (within @a slack).
    /// @throw ValueError naming the first offending node
    void validate(float slack = 1e-6f) const;

    /// Index of the last node with depth <= z, or size() if z is before the first node.
    /// The search starts at @a cursor (exponential search, then binary).
    std::size_t findSegment(double z, EvaluationCursor& cursor) const;

    std::string toString() const;

    bool operator==(const TransmittanceFunction& other) const;
    bool operator!=(const TransmittanceFunction& other) const { return !(*this == other); }

private:
    int mChannels;
    std::vector<float> mDepths;
    std::vector<float> mValues;
};

/// @brief Evaluation over raw node arrays (a function stored elsewhere, such as a pixel of a
/// loaded DTEX tile), with exactly the rules of TransmittanceFunction::evaluate: empty is 1,
/// constant outside the nodes, the value after a step, a NaN depth reads as "before the first
/// node". @a depths has @a count entries, @a values count * channels. Hot path: no checks.
void evaluateNodes(const float* depths, const float* values, std::size_t count, int channels, double z, float* out,
                   EvaluationCursor& cursor, Interpretation interpretation = Interpretation::Continuous);

/// A pixel's visibility is the same kind of function as a ray's transmittance.
using VisibilityFunction = TransmittanceFunction;

/// @brief The nodes of one pixel's function held elsewhere (a loaded DTEX tile, a bucket
/// filter's buffer), laid out as a TransmittanceFunction lays out its own: a view, valid while
/// the storage is. A pixel holds fewer than 2^32 nodes (the file's per-pixel index).
struct PixelNodes
{
    const float* depths = nullptr; ///< @c count depths, non-decreasing
    const float* values = nullptr; ///< @c count * channels values, node-major
    std::uint32_t count = 0;
    int channels = 1;

    /// A function holding a copy of the nodes.
    TransmittanceFunction toFunction() const;
    /// The nodes copied into @a f, reusing its memory.
    void copyTo(TransmittanceFunction& f) const;
};

/// @brief A function's own nodes as PixelNodes.
/// @throw ValueError if it has 2^32 nodes or more
PixelNodes nodesOf(const TransmittanceFunction& f);

std::ostream& operator<<(std::ostream& os, const TransmittanceFunction& function);

/// @brief The largest |a(z) - b(z)| over all depths and channels (exact for piecewise-linear
/// functions: it is checked at every node depth of both, on both sides of each step).
/// Functions with different channel counts are compared channel by channel, a grey function
/// standing for the same value in every channel.
double maxAbsDifference(const TransmittanceFunction& a, const TransmittanceFunction& b);

/// @brief The largest |a(z) - b(z)| over all depths and channels, each function read in its
/// own interpretation (e.g. the exact visibility, continuous, against a discrete map). Exact:
/// between consecutive node depths of either the difference is linear, so both limits at
/// every node depth are checked, in one ordered pass over both.
double maxAbsDifference(const TransmittanceFunction& a, Interpretation aInterpretation, const TransmittanceFunction& b,
                        Interpretation bInterpretation);

} // namespace dsm
