#include "scene/detail/DuplicateKeys.h"

#include "core/Error.h"

#include <map>
#include <vector>

namespace dsm {
namespace detail {

namespace {

// One open object or array of the text, and where the scan is in it.
struct Frame
{
    bool object = false;
    std::map<std::string, int> keys; // an object's keys so far, and their lines
    std::string key;                 // an object's current key
    int index = 0;                   // an array's current element
};

std::string pathOf(const std::vector<Frame>& frames)
{
    std::string path;
    for (const Frame& f : frames) {
        if (f.object) {
            path += (path.empty() ? "" : ".") + f.key;
        } else {
            path += "[" + std::to_string(f.index) + "]";
        }
    }
    return path;
}

} // namespace

void refuseDuplicateKeys(const std::string& text, const std::string& path)
{
    std::vector<Frame> frames;
    int line = 1;
    for (std::size_t i = 0; i < text.size(); ++i) {
        const char c = text[i];
        if (c == '\n') {
            ++line;
        } else if (c == '{' || c == '[') {
            frames.push_back(Frame{c == '{', {}, "", 0});
        } else if ((c == '}' || c == ']') && !frames.empty()) {
            frames.pop_back();
        } else if (c == ',' && !frames.empty() && !frames.back().object) {
            ++frames.back().index;
        } else if (c == '"') {
            // A string, its escapes kept as written (keys are compared as the file spells them).
            std::size_t end = i + 1;
            while (end < text.size() && text[end] != '"') {
                end += text[end] == '\\' ? 2 : 1;
            }
            const std::string word = text.substr(i + 1, end - i - 1);
            i = end;
            std::size_t next = end + 1;
            while (next < text.size() && (text[next] == ' ' || text[next] == '\t' || text[next] == '\r' ||
                                          text[next] == '\n')) {
                line += text[next] == '\n';
                ++next;
            }
            i = next - 1;
            if (next < text.size() && text[next] == ':' && !frames.empty() && frames.back().object) {
                Frame& object = frames.back();
                const auto [seen, fresh] = object.keys.emplace(word, line);
                object.key = word;
                if (!fresh) {
                    if (seen->second == line) {
                        DSM_THROW(SceneError, path << ": " << pathOf(frames) << " is given twice on line " << line
                                                   << ": a JSON object's keys must be unique");
                    }
                    DSM_THROW(SceneError, path << ": " << pathOf(frames) << " is given twice, at lines "
                                               << seen->second << " and " << line
                                               << ": a JSON object's keys must be unique");
                }
            }
        }
    }
}

} // namespace detail
} // namespace dsm
