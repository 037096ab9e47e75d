#pragma once
/// @file LittleEndian.h
/// @brief Kept for code that includes it: the little-endian helpers are core/ByteOrder.h's.
#include "core/ByteOrder.h"
