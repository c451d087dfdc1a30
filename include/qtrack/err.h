/* qtrack error codes: negative errno-style values returned by calls that can fail.
 * Own numbers (equal to Linux errno) so that the core needs no <errno.h>. */
#ifndef QTRACK_ERR_H
#define QTRACK_ERR_H

#define QT_OK 0
#define QT_EIO (-5)      /* transport or device failure */
#define QT_ENOMEM (-12)  /* caller's buffer too small */
#define QT_EINVAL (-22)  /* malformed argument or input */
#define QT_ERANGE (-34)  /* value outside the representable range (saturated) */

#endif
