// Symbol visibility for the framework libraries.
//
// The project builds with hidden visibility by default. Everything a plugin or the CLI uses
// from the framework is marked INTERACT2AR_API so that it, and its type information, is defined
// once, in the library that owns it (libinteract2ar_core for the plugin interfaces). That is what
// makes dynamic_cast and catch work across plugin boundaries.
#pragma once

#define INTERACT2AR_API __attribute__((visibility("default")))
