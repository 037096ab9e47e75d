#pragma once
/// @file MaxErrorCache.h
/// @brief max_error's choices kept beside the output, so that a rerun, a later frame or
/// another part of the map (a farm's tasks) takes the choice instead of measuring again.
///
/// A choice depends on the scene (its light, objects, camera and the data files they name),
/// the map's settings, the requested error, the knobs held fixed and the binary; it never
/// depends on a clock or the thread count (countedCost), so a choice with the same key is the
/// one a new pilot would make, and the map's bytes are the same.

#include "tune/MaxError.h"

#include <optional>
#include <string>

namespace dsm {

/// @brief What the choice depends on, as a 16-digit hexadecimal hash: the scene's light and
/// objects (frame paths substituted), camera and map settings, each data file's path, size and
/// modification time, @a maxError, @a fixed, and the running binary's (or module's) path,
/// size and modification time.
std::string maxErrorKey(const Scene& scene, double maxError, const ExplicitKnobs& fixed);

/// The cache file of @a key in @a folder: FOLDER/.dsm-max-error-KEY.json.
std::string maxErrorCachePath(const std::string& folder, const std::string& key);

/// The choice stored under @a key in @a folder, or nothing when there is none or it cannot be
/// read (a damaged or foreign file is ignored: the pilot measures again and replaces it).
std::optional<MaxErrorChoice> readCachedChoice(const std::string& folder, const std::string& key,
                                               const BakeSettings& base);

/// Stores @a choice under @a key in @a folder, atomically (a temporary renamed into place);
/// a folder that cannot be written is no error: the cache is an optimisation.
void writeCachedChoice(const std::string& folder, const std::string& key, const MaxErrorChoice& choice);

} // namespace dsm
