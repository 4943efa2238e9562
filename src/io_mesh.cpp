// OFF, OBJ and STL readers (placeholders until the full parsers land).
#include "detail/io_read.h"

namespace crest {
namespace detail {

RawSurface readPcd(const MappedFile& f, const ReadOptions&) { throw InputError(f.path(), "PCD reading is not implemented yet"); }
RawSurface readOff(const MappedFile& f, const ReadOptions&) { throw InputError(f.path(), "OFF reading is not implemented yet"); }
RawSurface readObj(const MappedFile& f, const ReadOptions&) { throw InputError(f.path(), "OBJ reading is not implemented yet"); }
RawSurface readStl(const MappedFile& f, const ReadOptions&) { throw InputError(f.path(), "STL reading is not implemented yet"); }

}  // namespace detail
}  // namespace crest
