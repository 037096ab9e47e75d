#pragma once
/// @file Error.h
/// @brief Typed exceptions of the toolkit and the streaming macro that builds them.
///
/// The library throws and never prints or exits; apps/ catches, prints one line and exits
/// non-zero. A message says what was expected, what was found, where, and what to do.
///
/// @code
/// DSM_THROW(ValueError, "opacity of hit " << i << " is " << o << ", expected a value in [0, 1]");
/// @endcode

#include <sstream>
#include <stdexcept>
#include <string>

namespace dsm {

/// Base class of every exception the toolkit throws.
class Error : public std::runtime_error
{
public:
    explicit Error(const std::string& message) : std::runtime_error(message) {}
};

/// An argument or computed value is outside its valid range (NaN opacity, negative weight...).
class ValueError : public Error
{
public:
    using Error::Error;
};

/// A request's arguments contradict each other or the scene (--region with a point light,
/// --min-samples above --samples): the command line's bad-argument exit (2), a ValueError to
/// every other caller.
class ArgumentError : public ValueError
{
public:
    using ValueError::ValueError;
};

/// A file does not follow its format (bad magic, truncated, corrupt table...).
class FormatError : public Error
{
public:
    using Error::Error;
};

/// A file could not be opened, read, written or renamed.
class IoError : public Error
{
public:
    using Error::Error;
};

/// The work was asked to stop (Ctrl-C, SIGTERM) and stopped cleanly, leaving no file.
class InterruptedError : public Error
{
public:
    using Error::Error;
};

/// A scene description is invalid (unknown key, missing file, bad light...).
class SceneError : public Error
{
public:
    using Error::Error;
};

} // namespace dsm

/// Throws @a ExceptionType with a message built by streaming @a message.
#define DSM_THROW(ExceptionType, message)                                                          \
    do {                                                                                           \
        std::ostringstream dsmThrowStream_;                                                        \
        dsmThrowStream_ << message;                                                                \
        throw ::dsm::ExceptionType(dsmThrowStream_.str());                                         \
    } while (false)
