// SPDX-License-Identifier: GPL-3.0-or-later
package lfslam.spy;

import java.lang.reflect.Field;
import java.net.DatagramSocket;
import java.util.ArrayList;
import java.util.List;
import lcm.spy.Spy;

/**
 * lfslam-spy's entry point: lcm-spy (lcm.spy.Spy, with the same options) whose multicast socket
 * asks for a receive buffer that holds lfslam's largest messages.
 *
 * <p>lcm-java's UDP multicast provider never sizes its socket's buffer, unlike C LCM's
 * recv_buf_size: with the kernel's default (net.core.rmem_default, 208 KiB on Debian) the
 * fragments of a 0.8 MB depth image overflow it and whole messages are lost (lcm-spy once showed
 * 5 of 58 LFSLAM_DEPTH messages). The size comes from the URL's recv_buf_size, as C LCM reads it,
 * else -Dlfslam.spy.recv_buf_size, else 32 MiB: the largest message on the bus, a raw snapshot of
 * five 5 MP cameras (lcm.publish_raw, 25 MB), fits. The kernel caps it at
 * net.core.rmem_max; what it granted is printed, with a warning when that is less than asked.
 */
public final class Main {
  static final int DEFAULT_RECV_BUF_SIZE = 32 << 20;

  private Main() {}

  public static void main(String[] args) throws Exception {
    String url = null;
    for (int i = 0; i < args.length; ++i) {
      String a = args[i];
      if (a.equals("-h") || a.equals("--help")) {
        Spy.usage();
        return;
      } else if ((a.equals("-l") || a.equals("--lcm-url")) && i + 1 < args.length) {
        url = args[++i];
      } else if (a.startsWith("--lcm-url=")) {
        url = a.substring("--lcm-url=".length());
      } else {
        System.err.println("lfslam-spy: unknown option " + a);
        Spy.usage();
        System.exit(2);
      }
    }
    String effective = url != null ? url : System.getenv("LCM_DEFAULT_URL");
    int asked;
    try {
      asked = recvBufSize(effective, System.getProperty("lfslam.spy.recv_buf_size"));
    } catch (IllegalArgumentException e) {
      System.err.println(e.getMessage());
      System.exit(2);
      return;
    }
    Spy spy = new Spy(url);
    for (DatagramSocket socket : multicastSockets(spy)) {
      socket.setReceiveBufferSize(asked);
      // What the kernel kept, capped by net.core.rmem_max (the JDK undoes Linux's doubling).
      int granted = socket.getReceiveBufferSize();
      System.out.println("lfslam-spy: receive buffer " + granted + " bytes (asked " + asked + ")");
      if (granted < asked) {
        System.err.println("lfslam-spy: the kernel gave " + granted + " of the " + asked
            + " receive-buffer bytes asked for: large messages will be lost; raise"
            + " net.core.rmem_max (docs/bringup.md, \"The LCM bus\")");
      }
    }
  }

  /** The receive buffer to ask for: the URL's recv_buf_size, else the property, else 32 MiB. */
  static int recvBufSize(String url, String property) {
    String value = property;
    if (url != null && url.indexOf('?') >= 0) {
      for (String option : url.substring(url.indexOf('?') + 1).split("&")) {
        if (option.startsWith("recv_buf_size=")) value = option.substring("recv_buf_size=".length());
      }
    }
    if (value == null) return DEFAULT_RECV_BUF_SIZE;
    try {
      int n = Integer.parseInt(value.trim());
      if (n > 0) return n;
    } catch (NumberFormatException e) {
      // reported below
    }
    throw new IllegalArgumentException("lfslam-spy: recv_buf_size '" + value
        + "' is not a positive number of bytes");
  }

  /**
   * The multicast sockets of the spy's LCM instance. lcm-java keeps them in package-private
   * fields (Spy.lcm, LCM.providers, UDPMulticastProvider.sock): read by reflection, and none is
   * returned where a field is missing (another lcm-java), so the spy still runs, as lcm-spy.
   */
  static List<DatagramSocket> multicastSockets(Spy spy) {
    List<DatagramSocket> sockets = new ArrayList<>();
    try {
      Object lcm = field(spy, "lcm");
      for (Object provider : (List<?>) field(lcm, "providers")) {
        if (!provider.getClass().getName().equals("lcm.lcm.UDPMulticastProvider")) continue;
        Object socket = field(provider, "sock");
        if (socket instanceof DatagramSocket) sockets.add((DatagramSocket) socket);
      }
    } catch (ReflectiveOperationException | ClassCastException e) {
      System.err.println("lfslam-spy: cannot size LCM's receive buffer in this lcm-java (" + e
          + "): large messages may be lost");
    }
    return sockets;
  }

  private static Object field(Object owner, String name) throws ReflectiveOperationException {
    Field f = owner.getClass().getDeclaredField(name);
    f.setAccessible(true);
    return f.get(owner);
  }
}
