#include "io/LookupContext.h"

namespace dsm {

void LookupContext::reset()
{
    mMapId = 0;
    mCursors.fill(CursorSlot());
    for (TileSlot& slot : mTiles) {
        slot = TileSlot();
    }
    mNextTileSlot = 0;
}

} // namespace dsm
